# libFuzzer targets (configure with -DRATEM_FUZZ=ON and clang; scripts/fuzz.sh).
# Each reads untrusted bytes the way the daemons and tools do; the seed corpus
# of each is tests/fuzz/corpus/<name>/.
function(ratem_fuzz name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

ratem_fuzz(fuzz_decode fuzz_decode.cc ratem_net)
ratem_fuzz(fuzz_snapshot fuzz_snapshot.cc ratem_persist)
ratem_fuzz(fuzz_config fuzz_config.cc ratemd_core)
ratem_fuzz(fuzz_readers fuzz_readers.cc ratem_io)
ratem_fuzz(fuzz_session fuzz_session.cc ratem_net)

# Writes a few valid datagrams as the seed corpus of fuzz_decode.
add_executable(fuzz_seeds fuzz_seeds.cc)
target_link_libraries(fuzz_seeds PRIVATE ratem_net)
target_link_options(fuzz_seeds PRIVATE -fsanitize=fuzzer-no-link)

# Writes the format-5 (places) snapshot seed of fuzz_snapshot.
add_executable(make_places_seed make_places_seed.cc)
target_link_libraries(make_places_seed PRIVATE ratem_persist ratem_world)
target_link_options(make_places_seed PRIVATE -fsanitize=fuzzer-no-link)

# Writes the seed programs of fuzz_session (tests/fuzz/fuzz_session.h).
add_executable(make_session_seeds make_session_seeds.cc)
target_link_options(make_session_seeds PRIVATE -fsanitize=fuzzer-no-link)
