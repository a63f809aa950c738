add_executable(ratem_bench clustering_bench.cc mapping_bench.cc)
target_link_libraries(ratem_bench PRIVATE ratem_clustering ratem_mapping benchmark::benchmark
                      benchmark::benchmark_main ratem_warnings)
