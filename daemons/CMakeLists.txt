add_executable(ratem-sim ratem-sim/main.cc)
target_link_libraries(ratem-sim PRIVATE ratem_tools ratem_sim ratem_io ratem_config CLI11::CLI11
                      ratem_warnings)
install(TARGETS ratem-sim RUNTIME DESTINATION bin)

add_library(ratemd_core STATIC
  ratemd/daemon.cc
  ratemd/daemon.h
  ratemd/daemon_options.cc
  ratemd/daemon_options.h
  ratemd/peers.h
  ratemd/realtime.cc
  ratemd/realtime.h)
target_include_directories(ratemd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ratemd)
target_link_libraries(ratemd_core PUBLIC ratem_node ratem_net ratem_net_udp ratem_peer_node ratem_persist ratem_config
                      Boost::headers spdlog::spdlog Threads::Threads PRIVATE ratem_warnings)

add_executable(ratemd ratemd/main.cc)
target_link_libraries(ratemd PRIVATE ratemd_core CLI11::CLI11 ratem_warnings)
install(TARGETS ratemd RUNTIME DESTINATION bin)

# Shared by the tools: sending to daemons, printing JSON.
add_library(ratem_tools STATIC common/cli_checks.h common/datagram_sender.cc
                        common/datagram_sender.h common/json_line.h common/udp_route.cc
                        common/udp_route.h)
target_include_directories(ratem_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(ratem_tools PUBLIC ratem_net ratem_node Boost::headers CLI11::CLI11
                      nlohmann_json::nlohmann_json
                      PRIVATE ratem_warnings)

add_executable(ratemctl ratemctl/main.cc ratemctl/map.cc ratemctl/map.h)
target_link_libraries(ratemctl PRIVATE ratem_tools ratem_net ratem_persist ratem_io CLI11::CLI11
                      Boost::headers nlohmann_json::nlohmann_json ratem_warnings)
install(TARGETS ratemctl RUNTIME DESTINATION bin)

add_executable(ratem-feed ratem-feed/main.cc)
target_link_libraries(ratem-feed PRIVATE ratem_tools ratem_net ratem_node ratem_io CLI11::CLI11 Boost::headers
                      ratem_warnings)
install(TARGETS ratem-feed RUNTIME DESTINATION bin)

# systemd units: one ratemd@<modality> instance per sensor, grouped by ratem.target.
# The unit names the programs by the prefix given at install time
# (cmake --install --prefix X), so it is written then, not at configure time.
install(FILES ../systemd/ratem.target DESTINATION lib/systemd/system)
install(CODE "
  set(RATEM_BINDIR \"\${CMAKE_INSTALL_PREFIX}/bin\")
  set(RATEM_DATADIR \"\${CMAKE_INSTALL_PREFIX}/share/ratem\")
  set(unit \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system/ratemd@.service\")
  message(STATUS \"Installing: \${unit}\")
  configure_file(\"${PROJECT_SOURCE_DIR}/systemd/ratemd@.service.in\" \"\${unit}\" @ONLY)
")

add_executable(ratem-record ratem-record/main.cc)
target_link_libraries(ratem-record PRIVATE ratem_tools ratem_net CLI11::CLI11 Boost::headers
                      ratem_warnings)
install(TARGETS ratem-record RUNTIME DESTINATION bin)

add_executable(ratem-world ratem-world/main.cc)
target_link_libraries(ratem-world PRIVATE ratem_tools ratem_world ratem_config ratem_io ratem_net CLI11::CLI11 Boost::headers
                      ratem_warnings)
install(TARGETS ratem-world RUNTIME DESTINATION bin)

# ROS 1 (RATEM_HAVE_ROS, see the top CMakeLists.txt): the bag input of
# ratem-sim and ratem-feed (--rosbag), and the bridge ratem-ros.
if(RATEM_HAVE_ROS)
  foreach(tool ratem-sim ratem-feed)
    target_link_libraries(${tool} PRIVATE ratem_io_rosbag)
    target_compile_definitions(${tool} PRIVATE RATEM_HAVE_ROS=1)
  endforeach()
endif()
