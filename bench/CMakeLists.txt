add_executable(ratem_bench clustering_bench.cc mapping_bench.cc)
target_link_libraries(ratem_bench PRIVATE ratem_clustering ratem_mapping benchmark::benchmark
                      benchmark::benchmark_main ratem_warnings)
# The long run of the map (a plain program: one run of 10^6 events, not a
# repeated micro-benchmark).
add_executable(map_longrun map_longrun.cc)
target_link_libraries(map_longrun PRIVATE ratem_mapping ratem_warnings)
