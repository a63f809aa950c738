add_executable(ratem-sim ratem-sim/main.cc)
target_link_libraries(ratem-sim PRIVATE ratem_sim ratem_config CLI11::CLI11 ratem_warnings)
install(TARGETS ratem-sim RUNTIME DESTINATION bin)
