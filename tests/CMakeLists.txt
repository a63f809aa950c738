include(GoogleTest)

# One test program per component, mirroring libratem/.
# LOCK names a ctest RESOURCE_LOCK: tests that hold the same one never run at
# the same time.
function(ratem_test name)
  cmake_parse_arguments(T "" "LOCK" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main ratem_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  # Tests find the programs and shipped files through these paths.
  target_compile_definitions(${name} PRIVATE RATEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             RATEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(T_LOCK)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES RESOURCE_LOCK ${T_LOCK})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

ratem_test(clustering_test SOURCES clustering/sensor_clustering_test.cc clustering/front_end_test.cc
           clustering/place_clustering_test.cc clustering/foreground_test.cc
           LIBS ratem_clustering ratem_metrics ratem_world)
ratem_test(scan_test SOURCES scan/matcher_test.cc LIBS ratem_scan)
ratem_test(mapping_test SOURCES mapping/temporal_map_test.cc mapping/mapping_options_test.cc
           mapping/map_bounds_test.cc mapping/context_test.cc mapping/slot_pool_test.cc
           LIBS ratem_mapping)
ratem_test(metrics_test SOURCES metrics/prediction_score_test.cc metrics/evaluation_test.cc
           LIBS ratem_metrics)
ratem_test(node_test SOURCES node/modality_node_test.cc LIBS ratem_node)
ratem_test(config_test SOURCES config/config_file_test.cc config/schema_test.cc
           config/command_line_test.cc config/shipped_configs_test.cc config/world_config_test.cc
           LIBS ratem_config ratem_world_config ratem_sim_config)
ratem_test(sim_test SOURCES sim/paper_experiments_test.cc sim/robustness_test.cc sim/scenario_test.cc
           LIBS ratem_sim)
ratem_test(ratem_sim_cli_test SOURCES daemons/ratem_sim_cli_test.cc LIBS ratem_common
           nlohmann_json::nlohmann_json)
add_dependencies(ratem_sim_cli_test ratem-sim ratem-world)
ratem_test(net_test SOURCES net/codec_test.cc net/datagram_log_test.cc net/endpoint_test.cc
           net/fragments_test.cc net/peers_test.cc net/session_test.cc
           LIBS ratem_net PkgConfig::SODIUM)
# Membership and ratemd's logic (PeerNode) over the in-memory network, in
# virtual time: the peer scenarios of the daemon tests in seconds.
ratem_test(net_sim_test SOURCES net/memory_transport_test.cc net/membership_test.cc
           net/peer_node_test.cc net/partition_test.cc LIBS ratem_peer_node ratem_sim
           PkgConfig::SODIUM)
ratem_test(persist_test SOURCES persist/snapshot_test.cc LIBS ratem_persist ratem_world)
ratem_test(options_test SOURCES config/fingerprint_golden_test.cc config/option_tables_test.cc
           config/daemon_options_test.cc LIBS ratem_config ratem_persist ratemd_core)
ratem_test(daemon_unit_test SOURCES daemons/peers_test.cc daemons/daemon_stop_test.cc
           LIBS ratemd_core)
# The daemon tests run their daemons and feeders under SCHED_FIFO and measure
# figures that hang on milliseconds: two of them at once on this project's two
# cores would delay each other's realtime threads, so they take turns.
ratem_test(ratemd_test SOURCES daemons/ratemd_test.cc LIBS ratem_net ratem_sim ratem_io
           nlohmann_json::nlohmann_json LOCK realtime_daemons)
target_include_directories(ratemd_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
if(RATEM_SANITIZE)
  # Its bounds on wall-clock delays allow for the slower processes.
  target_compile_definitions(ratemd_test PRIVATE RATEM_SANITIZED)
endif()
add_dependencies(ratemd_test ratemd ratemctl ratem-feed)
ratem_test(security_test SOURCES daemons/security_test.cc LIBS ratem_net nlohmann_json::nlohmann_json
           LOCK realtime_daemons)
target_include_directories(security_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(security_test ratemd ratemctl)
ratem_test(output_test SOURCES daemons/output_test.cc LIBS ratem_net ratem_world
           nlohmann_json::nlohmann_json)
target_include_directories(output_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(output_test ratemd ratemctl)
# The attacks of docs/reliability.md: run by scripts/attacks.sh, not by ctest.
add_executable(ratem-attacks daemons/attacks.cc)
target_link_libraries(ratem-attacks PRIVATE ratem_net nlohmann_json::nlohmann_json GTest::gtest
                      GTest::gtest_main ratem_warnings)
target_include_directories(ratem-attacks PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common
                                                 ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
target_compile_definitions(ratem-attacks PRIVATE RATEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 RATEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(ratem-attacks ratemd ratemctl)
ratem_test(netns_test SOURCES daemons/netns_test.cc LIBS ratem_sim ratem_io nlohmann_json::nlohmann_json
           LOCK realtime_daemons)
target_include_directories(netns_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(netns_test ratemd ratemctl ratem-feed)
add_test(NAME systemd_units_verify COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemons/systemd_units_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(systemd_units_verify PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME install_layout COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemons/install_test.sh
                                     ${PROJECT_BINARY_DIR})
ratem_test(world_test SOURCES world/world_test.cc LIBS ratem_world)
ratem_test(io_test SOURCES io/carmen_test.cc io/events_csv_test.cc io/lines_test.cc
           io/samples_csv_test.cc
           LIBS ratem_io)
ratem_test(real_logs_test SOURCES sim/real_logs_test.cc LIBS ratem_io ratem_sim)
ratem_test(world_map_test SOURCES sim/world_map_test.cc LIBS ratem_sim ratem_world)
add_test(NAME readme_config_keys COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemons/readme_keys_test.sh
         ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
add_test(NAME world_config_keys COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemons/world_config_test.sh
         ${PROJECT_BINARY_DIR})
add_test(NAME clang_format COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/format_test.sh ${PROJECT_SOURCE_DIR})
# The arrows between libratem's folders (docs/design.md, "Layout").
add_test(NAME layering COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(clang_format PROPERTIES SKIP_RETURN_CODE 77)
# ratem-relay: a UDP proxy that drops, duplicates, delays and reorders datagrams
# between daemons on loopback (no tc netem here); beside the daemons it serves.
add_executable(ratem-relay tools/ratem_relay.cc)
target_link_libraries(ratem-relay PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json ratem_warnings)
set_target_properties(ratem-relay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/daemons)
ratem_test(relay_test SOURCES daemons/relay_test.cc LIBS ratem_sim ratem_io nlohmann_json::nlohmann_json
           LOCK realtime_daemons)
target_include_directories(relay_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(relay_test ratemd ratemctl ratem-feed ratem-relay)
ratem_test(record_test SOURCES daemons/record_test.cc LIBS ratem_net)
target_include_directories(record_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(record_test ratemd ratemctl ratem-feed ratem-record)
# ratemctl map of a large snapshot (graphviz) and ratemctl watch --json and its table.
ratem_test(map_watch_test SOURCES daemons/map_watch_test.cc LIBS ratem_net
           nlohmann_json::nlohmann_json)
target_include_directories(map_watch_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(map_watch_test ratemd ratemctl)
# The tools in sessions: ratem-feed, ratem-world and ratemctl listen
# against net::Sessions in the test and against ratemd, on loopback.
ratem_test(tools_session_test SOURCES daemons/tools_session_test.cc LIBS ratem_net
           nlohmann_json::nlohmann_json)
target_include_directories(tools_session_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(tools_session_test ratemd ratemctl ratem-feed ratem-world)
# The tools' library pieces (daemons/common/) on loopback, without a daemon.
ratem_test(tools_lib_test SOURCES tools/tool_main_test.cc tools/status_client_test.cc
           tools/feeder_test.cc tools/recorder_test.cc LIBS ratem_status_client ratem_feeder ratem_recorder)
# UdpTransport on real loopback sockets: kernel time stamps, batches.
ratem_test(udp_transport_test SOURCES net/udp_transport_test.cc LIBS ratem_net_udp)
# No heap allocation per datagram on the hot path: its own program, because it
# replaces the global operator new.
ratem_test(hot_path_alloc_test SOURCES net/hot_path_alloc_test.cc LIBS ratem_peer_node ratem_net_udp)
# A garbage flood of the sensor port against the peer and status ports; it
# loads both cores, so it takes turns with the timing-critical daemon tests.
ratem_test(flood_test SOURCES daemons/flood_test.cc LIBS ratem_net nlohmann_json::nlohmann_json
           LOCK realtime_daemons)
target_include_directories(flood_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(flood_test ratemd ratemctl)
if(RATEM_SANITIZE)
  # The sanitized daemon and flooder would saturate both cores at the plain rate.
  target_compile_definitions(flood_test PRIVATE RATEM_SANITIZED)
endif()
# The Python client (scripts/python/ratem_client.py): its datagrams against
# the C++ codec, and it and the example driver against real daemons, run by
# Debian's /usr/bin/python3 with the generated ratem_pb2.py.
ratem_test(python_client_test SOURCES daemons/python_client_test.cc LIBS ratem_net
           nlohmann_json::nlohmann_json LOCK realtime_daemons)
target_include_directories(python_client_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(python_client_test ratemd ratemctl ratem-relay ratem_proto_python)
# ratem-session-peer: net::Sessions over a UDP socket on loopback, and the
# Python session layer (scripts/python/ratem_session.py) against it both ways,
# without a daemon (tests/python/session_interop.py).
add_executable(ratem-session-peer tools/session_peer.cc)
target_link_libraries(ratem-session-peer PRIVATE ratem_net CLI11::CLI11 nlohmann_json::nlohmann_json
                      ratem_warnings)
set_target_properties(ratem-session-peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                    ${PROJECT_BINARY_DIR}/daemons)
ratem_test(python_session_test SOURCES daemons/python_session_test.cc LIBS ratem_net
           nlohmann_json::nlohmann_json)
target_include_directories(python_session_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
add_dependencies(python_session_test ratem-session-peer ratem_proto_python)
# ROS 1 (RATEM_HAVE_ROS): bags, and the bridge ratem-ros against a rosmaster
# of the test's own. The code that includes ROS headers is C++17
# (libratem/io/rosbag_reader.h says why): ratem_ros_fixtures.
if(RATEM_HAVE_ROS)
  add_library(ratem_ros_fixtures STATIC ros/ros_fixtures.cc ros/ros_fixtures.h)
  set_target_properties(ratem_ros_fixtures PROPERTIES CXX_STANDARD 17)
  target_link_libraries(ratem_ros_fixtures PRIVATE ratem_ros_libs ratem_warnings)
  ratem_test(rosbag_test SOURCES ros/rosbag_test.cc LIBS ratem_io_rosbag ratem_ros_fixtures
             nlohmann_json::nlohmann_json)
  target_include_directories(rosbag_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
  add_dependencies(rosbag_test ratem-sim ratem-feed ratemd ratemctl)
  # The robot of the bridge tests: a roscpp node that publishes LaserScans and
  # tf and records the results and markers it receives (C++17).
  add_executable(ratem-ros-test-node ros/ros_test_node.cc)
  set_target_properties(ratem-ros-test-node PROPERTIES CXX_STANDARD 17 RUNTIME_OUTPUT_DIRECTORY
                                                       ${PROJECT_BINARY_DIR}/daemons)
  target_link_libraries(ratem-ros-test-node PRIVATE ratem_ros1_io ratem_msgs ratem_ros_libs
                        CLI11::CLI11 nlohmann_json::nlohmann_json ratem_warnings)
  target_include_directories(ratem-ros-test-node PRIVATE ${PROJECT_SOURCE_DIR}/libratem)
  ratem_test(ros_bridge_test SOURCES ros/ros_bridge_test.cc LIBS ratem_io_rosbag
             nlohmann_json::nlohmann_json)
  target_include_directories(ros_bridge_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
  add_dependencies(ros_bridge_test ratem-ros ratem-ros-test-node ratemd ratemctl)
  if(TARGET ratem_msgs_python)
    add_dependencies(ros_bridge_test ratem_msgs_python)
  endif()
  ratem_test(result_link_test SOURCES ros/result_link_test.cc LIBS ratem_ros_link ratem_net)
  target_include_directories(result_link_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/daemons)
  ratem_test(markers_test SOURCES ros/markers_test.cc LIBS ratem_ros_markers)
  set_target_properties(markers_test PROPERTIES CXX_STANDARD 17)
endif()
