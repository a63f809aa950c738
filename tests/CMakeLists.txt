include(GoogleTest)

# One test program per component, mirroring libratem/.
function(ratem_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main ratem_warnings)
  # Tests find the programs and shipped files through these paths.
  target_compile_definitions(${name} PRIVATE RATEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             RATEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

ratem_test(clustering_test SOURCES clustering/sensor_clustering_test.cc LIBS ratem_clustering)
ratem_test(mapping_test SOURCES mapping/temporal_map_test.cc mapping/mapping_options_test.cc
           LIBS ratem_mapping)
ratem_test(metrics_test SOURCES metrics/prediction_score_test.cc LIBS ratem_metrics)
ratem_test(node_test SOURCES node/modality_node_test.cc LIBS ratem_node)
ratem_test(config_test SOURCES config/toml_test.cc config/schema_test.cc config/shipped_configs_test.cc
           LIBS ratem_config)
ratem_test(sim_test SOURCES sim/paper_experiments_test.cc sim/robustness_test.cc sim/events_csv_test.cc
           LIBS ratem_sim)
ratem_test(ratem_sim_cli_test SOURCES daemons/ratem_sim_cli_test.cc LIBS ratem_common)
add_dependencies(ratem_sim_cli_test ratem-sim)
