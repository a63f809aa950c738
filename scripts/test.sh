#!/usr/bin/env bash
# Builds ratem and runs every test tier. This is what CI runs.
#   1. unit and daemon tests: ctest on build/ (plain build, warnings are
#      errors), then a Release build of the programs (build-release/);
#   2. sanitizers: the same tests built with AddressSanitizer and
#      UndefinedBehaviorSanitizer in build-asan/ (the checks that only read
#      sources or scripts, such as clang_format, and the 100 s bifurcation
#      over UDP run in tier 1 only; one test at a time, as the daemon tests
#      bound wall-clock delays);
#   3. fuzz smoke: each libFuzzer target of tests/fuzz for 10 s from its seed
#      corpus (scripts/fuzz.sh 10; clang from Debian).
# Usage: scripts/test.sh [--tier 1|2|3] [ctest arguments for tiers 1 and 2]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/ccache.sh

tiers=(1 2 3)
if [ "${1:-}" = "--tier" ]; then
  tiers=("$2")
  shift 2
fi
source_only='clang_format|layering|readme_config_keys|systemd_units_verify|install_layout'
# Tier 2 also leaves out the 100 s bifurcation over UDP on arrival time: tier 1
# runs it for its figures, and under the sanitizers the same daemons and code
# paths run in RatemdTest.BifurcationOnTheSensorsOwnClock (10 s) and
# NetnsTest.BifurcationAcrossHostsFoundByMulticast, which keeps the whole run
# under 40 minutes on this project's 2-core machine.
sanitizer_skip="$source_only|RatemdTest.BifurcationOverUdp"
started=$(date +%s)
tier_done() { echo "test.sh: tier $1 passed ($(( $(date +%s) - started )) s since start)"; }

for tier in "${tiers[@]}"; do
  case "$tier" in
    1)
      ./scripts/build.sh
      (cd build && ctest --output-on-failure -j "$(nproc)" --timeout 600 "$@")
      # A user's Release build (-O3, warnings not errors) of the programs.
      cmake -S . -B build-release -DCMAKE_BUILD_TYPE=Release -DRATEM_BUILD_TESTS=OFF \
        -DRATEM_BUILD_BENCH=OFF >/dev/null
      cmake --build build-release -j "$(nproc)" >/dev/null
      tier_done 1
      ;;
    2)
      ./scripts/deps.sh
      # -O1 -g1, as the sanitizers' documentation advises: line tables are
      # enough for their stack traces, and it compiles in less than half the
      # time of -O2 -g (60 s against 26 s for tests/persist/snapshot_test.cc).
      cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRATEM_SANITIZE=ON -DRATEM_WERROR=ON \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DRATEM_BUILD_BENCH=OFF >/dev/null
      cmake --build build-asan -j "$(nproc)"
      (cd build-asan &&
        ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
        UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        ctest --output-on-failure -j 1 --timeout 900 -E "$sanitizer_skip" "$@")
      tier_done 2
      ;;
    3)
      ./scripts/fuzz.sh 10
      tier_done 3
      ;;
    *)
      echo "test.sh: unknown tier $tier (1, 2 or 3)" >&2
      exit 2
      ;;
  esac
done
