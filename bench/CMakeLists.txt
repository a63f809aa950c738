add_executable(ratem_bench clustering_bench.cc mapping_bench.cc)
target_link_libraries(ratem_bench PRIVATE ratem_clustering ratem_mapping benchmark::benchmark
                      benchmark::benchmark_main ratem_warnings)
# The long run of the map (a plain program: one run of 10^6 events, not a
# repeated micro-benchmark).
add_executable(map_longrun map_longrun.cc)
target_link_libraries(map_longrun PRIVATE ratem_mapping ratem_warnings)
# The hot path on the wire: a probe against ratemd, the raw UDP
# echo and, when liblcm-dev is installed, the LCM echo; and the session
# layer's costs against the shared-key MAC.
add_executable(wire_probe wire_probe.cc)
target_link_libraries(wire_probe PRIVATE ratem_net ratem_net_udp CLI11::CLI11 Threads::Threads
                      PkgConfig::SODIUM ratem_warnings)
# Found by hand: Debian's lcm.pc requires glib-2.0's .pc, which liblcm-dev
# does not pull in; lcm.h itself needs nothing of glib.
find_library(LCM_LIBRARY lcm)
find_path(LCM_INCLUDE_DIR lcm/lcm.h)
if(LCM_LIBRARY AND LCM_INCLUDE_DIR)
  target_include_directories(wire_probe SYSTEM PRIVATE ${LCM_INCLUDE_DIR})
  target_link_libraries(wire_probe PRIVATE ${LCM_LIBRARY})
  target_compile_definitions(wire_probe PRIVATE RATEM_HAVE_LCM)
endif()
# The scan_match front end per scan against maps of 100 to 5 000 places.
add_executable(places_bench places_bench.cc)
target_link_libraries(places_bench PRIVATE ratem_clustering ratem_warnings)
