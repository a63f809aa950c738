# libratem: the pure algorithm core (no sockets, threads or clocks) and the
# pieces the programs share. One target per component; every file is named.

add_library(ratem_common INTERFACE)
target_include_directories(ratem_common INTERFACE ${PROJECT_SOURCE_DIR}/libratem)
target_sources(ratem_common INTERFACE FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}/libratem
               FILES common/enum_names.h common/names.h common/option_table.h
                     common/options_error.h common/samples.h common/time.h)
target_link_libraries(ratem_common INTERFACE Eigen3::Eigen)

# Range scans: beam geometry, preparation, correlative matching with its
# gates, and the descriptor index of the place cells (docs/design.md, "Places").
add_library(ratem_scan STATIC
  scan/descriptor_index.cc
  scan/descriptor_index.h
  scan/geometry.cc
  scan/geometry.h
  scan/matcher.cc
  scan/matcher.h)
target_link_libraries(ratem_scan PUBLIC ratem_common PRIVATE nanoflann::nanoflann ratem_warnings)

add_library(ratem_clustering STATIC
  clustering/clusterer.cc
  clustering/clusterer.h
  clustering/clustering_options.cc
  clustering/clustering_options.h
  clustering/foreground.cc
  clustering/foreground.h
  clustering/front_end.cc
  clustering/front_end.h
  clustering/network_base.h
  clustering/observation.h
  clustering/place_clustering.cc
  clustering/place_clustering.h
  clustering/sensor_clustering.cc
  clustering/sensor_clustering.h)
target_link_libraries(ratem_clustering PUBLIC ratem_common ratem_scan Eigen3::Eigen PRIVATE ratem_warnings)

add_library(ratem_mapping STATIC
  mapping/map_consolidation.cc
  mapping/map_dot.cc
  mapping/map_dot.h
  mapping/map_internal.h
  mapping/map_persistence.cc
  mapping/map_prediction.cc
  mapping/map_storage.cc
  mapping/map_storage.h
  mapping/mapping_options.cc
  mapping/mapping_options.h
  mapping/temporal_map.cc
  mapping/temporal_map.h)
target_link_libraries(ratem_mapping PUBLIC ratem_common PRIVATE ratem_warnings)

add_library(ratem_metrics STATIC
  metrics/evaluation.cc
  metrics/evaluation.h
  metrics/place_score.cc
  metrics/place_score.h
  metrics/prediction_score.cc
  metrics/prediction_score.h)
target_link_libraries(ratem_metrics PUBLIC ratem_common Boost::headers PRIVATE ratem_warnings)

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
  config/option_binding.h
  config/algorithm_config.cc
  config/algorithm_config.h)
target_link_libraries(ratem_config PUBLIC ratem_clustering ratem_mapping CLI11::CLI11
                      PRIVATE tomlplusplus::tomlplusplus ratem_warnings)

add_library(ratem_sim STATIC
  sim/sample_run.cc
  sim/sample_run.h
  sim/scenario.cc
  sim/scenario.h
  sim/simulator.cc
  sim/simulator.h)
target_link_libraries(ratem_sim PUBLIC ratem_node PRIVATE ratem_warnings)

# The [scenario] keys of ratem-sim.
add_library(ratem_sim_config STATIC
  sim/scenario_config.cc
  sim/scenario_config.h)
target_link_libraries(ratem_sim_config PUBLIC ratem_sim ratem_config PRIVATE ratem_warnings)

find_package(ZLIB REQUIRED)
# The wire protocol and membership, pure: the codec, the datagram log,
# endpoints, the peer table, the Transport interface and an in-memory network
# in virtual time.
add_library(ratem_net STATIC
  net/codec.cc
  net/fragments.cc
  net/fragments.h
  net/codec.h
  net/datagram_log.cc
  net/datagram_log.h
  net/endpoint.cc
  net/endpoint.h
  net/identity.cc
  net/identity.h
  net/membership.cc
  net/membership.h
  net/memory_transport.cc
  net/memory_transport.h
  net/peers.cc
  net/peers.h
  net/secure_transport.cc
  net/secure_transport.h
  net/session.cc
  net/session.h
  net/transport.h)
target_link_libraries(ratem_net PUBLIC ratem_proto ratem_common Boost::headers ZLIB::ZLIB
                      PRIVATE ratem_warnings PkgConfig::SODIUM)

# The one Transport over real sockets (Boost.Asio UDP), apart so that the pure
# libraries never link sockets.
add_library(ratem_net_udp STATIC
  net/udp_transport.cc
  net/udp_transport.h)
target_link_libraries(ratem_net_udp PUBLIC ratem_net Boost::headers PRIVATE ratem_warnings)

# A modality node on the network (membership, sensor port, status, results)
# over any Transport: what ratemd runs, and what the in-memory tests drive.
# Its own folder: it joins net/ and node/, and net/ does not depend on node/.
add_library(ratem_peer_node STATIC
  peer/peer_node.cc
  peer/peer_node.h)
target_link_libraries(ratem_peer_node PUBLIC ratem_net ratem_node PRIVATE ratem_warnings)

add_library(ratem_persist STATIC
  persist/snapshot.cc
  persist/snapshot.h)
target_link_libraries(ratem_persist PUBLIC ratem_proto ratem_node PRIVATE ratem_warnings ZLIB::ZLIB)

add_library(ratem_world STATIC
  world/world.cc
  world/world.h)
target_link_libraries(ratem_world PUBLIC ratem_common ratem_scan Eigen3::Eigen PRIVATE ratem_warnings)

# The [world] keys of ratem-world.
add_library(ratem_world_config STATIC
  world/world_config.cc
  world/world_config.h)
target_link_libraries(ratem_world_config PUBLIC ratem_world ratem_config PRIVATE ratem_warnings)

add_library(ratem_io STATIC
  io/carmen.cc
  io/carmen.h
  io/csv.cc
  io/csv.h
  io/csv_writer.cc
  io/csv_writer.h
  io/events_csv.cc
  io/events_csv.h
  io/lines.cc
  io/lines.h
  io/samples_csv.cc
  io/samples_csv.h)
# The readers depend on the common sample types only, not on the simulator or the node.
target_link_libraries(ratem_io PUBLIC ratem_common ratem_scan ZLIB::ZLIB PRIVATE ratem_warnings)

# A ROS 1 bag's LaserScans as samples, and the rules for a live LaserScan
# (ratem-ros): only where the ROS packages are (RATEM_HAVE_ROS). ROS 1's
# message headers do not compile as C++20, so the code that includes them is
# C++17 (ratem_ros1_io), behind a header of plain types (io/rosbag_reader.h).
if(RATEM_HAVE_ROS)
  add_library(ratem_ros_libs INTERFACE)
  target_include_directories(ratem_ros_libs SYSTEM INTERFACE ${ROS1_BAG_INCLUDES})
  target_link_libraries(ratem_ros_libs INTERFACE PkgConfig::ROS1 ${ROS1_ROSBAG_STORAGE}
                        ${ROS1_CONSOLE_BRIDGE})
  add_library(ratem_ros1_io STATIC
    io/rosbag_reader.cc
    io/rosbag_reader.h
    io/ros_laser_scan.h)
  set_target_properties(ratem_ros1_io PROPERTIES CXX_STANDARD 17)
  target_include_directories(ratem_ros1_io PUBLIC ${PROJECT_SOURCE_DIR}/libratem)
  target_link_libraries(ratem_ros1_io PRIVATE ratem_ros_libs ratem_warnings)
  add_library(ratem_io_rosbag STATIC
    io/rosbag_scans.cc
    io/rosbag_scans.h)
  target_link_libraries(ratem_io_rosbag PUBLIC ratem_io ratem_ros1_io PRIVATE ratem_net
                        ratem_warnings)
endif()
