cmake_minimum_required(VERSION 3.25)
project(ratem VERSION 0.1.0 DESCRIPTION "Robust Asynchronous Temporal Event Mapping" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# Off for users (a newer compiler may warn where this one does not); on in
# scripts/build.sh and scripts/test.sh, so that CI fails on a warning.
option(RATEM_WERROR "Treat compiler warnings as errors" OFF)
option(RATEM_BUILD_TESTS "Build the tests" ON)
option(RATEM_BUILD_BENCH "Build the benchmarks" ON)
# The test tiers of scripts/test.sh: a sanitizer build that runs the unit and
# daemon tests, and libFuzzer targets (clang) for everything that reads
# untrusted bytes.
option(RATEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RATEM_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)
if(RATEM_SANITIZE OR RATEM_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RATEM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Every dependency comes from Debian (see scripts/deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(Protobuf REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_package(tomlplusplus 3.3 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(nanoflann 1.4 REQUIRED)
find_program(DOT_EXECUTABLE dot REQUIRED)
# Boost 1.74's coroutine support does not compile as C++20 with GCC 12
# (awaitable.hpp lacks <utility>); ratem does not use it.
add_compile_definitions(BOOST_ASIO_DISABLE_CO_AWAIT)

# Warning flags for the project's own targets only.
add_library(ratem_warnings INTERFACE)
target_compile_options(ratem_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(RATEM_WERROR)
  target_compile_options(ratem_warnings INTERFACE -Werror)
endif()

add_subdirectory(proto)
add_subdirectory(libratem)
add_subdirectory(daemons)
add_subdirectory(config)

if(RATEM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RATEM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(RATEM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
