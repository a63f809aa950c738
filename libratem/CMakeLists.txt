# libratem: the pure algorithm core (no sockets, threads or clocks) and the
# pieces the programs share. One target per component; every file is named.

add_library(ratem_common INTERFACE)
target_include_directories(ratem_common INTERFACE ${PROJECT_SOURCE_DIR}/libratem)
target_sources(ratem_common INTERFACE FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}/libratem
               FILES common/names.h common/options_error.h common/time.h)

add_library(ratem_clustering STATIC
  clustering/clustering_options.cc
  clustering/clustering_options.h
  clustering/front_end.cc
  clustering/front_end.h
  clustering/sensor_clustering.cc
  clustering/sensor_clustering.h)
target_link_libraries(ratem_clustering PUBLIC ratem_common Eigen3::Eigen PRIVATE ratem_warnings)

add_library(ratem_mapping STATIC
  mapping/mapping_options.cc
  mapping/mapping_options.h
  mapping/temporal_map.cc
  mapping/temporal_map.h)
target_link_libraries(ratem_mapping PUBLIC ratem_common PRIVATE ratem_warnings)

add_library(ratem_metrics STATIC
  metrics/evaluation.cc
  metrics/evaluation.h
  metrics/prediction_score.cc
  metrics/prediction_score.h)
target_link_libraries(ratem_metrics PUBLIC ratem_common PRIVATE ratem_warnings)

add_library(ratem_node STATIC
  node/modality_node.cc
  node/modality_node.h)
target_link_libraries(ratem_node PUBLIC ratem_clustering ratem_mapping ratem_metrics
                      PRIVATE ratem_warnings)

add_library(ratem_config STATIC
  config/schema.cc
  config/schema.h
  config/command_line.cc
  config/command_line.h
  config/algorithm_config.cc
  config/algorithm_config.h)
target_link_libraries(ratem_config PUBLIC ratem_clustering ratem_mapping CLI11::CLI11
                      PRIVATE tomlplusplus::tomlplusplus ratem_warnings)

add_library(ratem_sim STATIC
  sim/events_csv.cc
  sim/events_csv.h
  sim/sample_run.cc
  sim/sample_run.h
  sim/samples.h
  sim/scenario.cc
  sim/scenario.h
  sim/simulator.cc
  sim/simulator.h)
target_link_libraries(ratem_sim PUBLIC ratem_node PRIVATE ratem_warnings)

add_library(ratem_net STATIC
  net/codec.cc
  net/codec.h)
target_link_libraries(ratem_net PUBLIC ratem_proto ratem_common PRIVATE ratem_warnings
                      PkgConfig::SODIUM)

find_package(ZLIB REQUIRED)
add_library(ratem_persist STATIC
  persist/snapshot.cc
  persist/snapshot.h)
target_link_libraries(ratem_persist PUBLIC ratem_proto ratem_node PRIVATE ratem_warnings ZLIB::ZLIB)

add_library(ratem_world STATIC
  world/world.cc
  world/world.h)
target_link_libraries(ratem_world PUBLIC ratem_common Eigen3::Eigen PRIVATE ratem_warnings)

add_library(ratem_io STATIC
  io/carmen.cc
  io/carmen.h
  io/samples_csv.cc
  io/samples_csv.h)
target_link_libraries(ratem_io PUBLIC ratem_sim ZLIB::ZLIB PRIVATE ratem_warnings)
