#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang (build-fuzz/) and runs
# each for SECONDS (default 60) from its seed corpus in tests/fuzz/corpus/.
# What libFuzzer adds goes to a temporary folder; the seeds are not changed.
# A crash, leak or sanitizer finding fails the run and leaves its input in
# build-fuzz/findings/.
# Usage: scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/ccache.sh

seconds=${1:-60}
./scripts/deps.sh
# -O1 -g1, as libFuzzer's documentation builds: line tables for the
# sanitizers' reports, and a quicker build for CI's 10 s smoke.
CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRATEM_FUZZ=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DRATEM_BUILD_TESTS=OFF -DRATEM_BUILD_BENCH=OFF -DRATEM_WERROR=OFF >/dev/null
targets=(decode snapshot config readers session)
# fuzz_session keeps its two parties across inputs, so that most inputs end
# with more allocated than freed, and libFuzzer would run each again under a
# leak check (a quarter of the runs); LeakSanitizer still checks at exit.
declare -A options=([session]="-detect_leaks=0")
cmake --build build-fuzz -j "$(nproc)" --target "${targets[@]/#/fuzz_}" >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p build-fuzz/findings
failed=0
for t in "${targets[@]}"; do
  mkdir -p "$work/$t"
  # shellcheck disable=SC2086 # the options are words
  if build-fuzz/tests/fuzz/fuzz_$t -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
      ${options[$t]:-} -artifact_prefix=build-fuzz/findings/$t- "$work/$t" "tests/fuzz/corpus/$t" \
      >"$work/$t.log" 2>&1; then
    echo "fuzz: $t: $(grep -o 'Done [0-9]* runs in [0-9]* second(s)' "$work/$t.log"), no finding"
  else
    echo "fuzz: $t: FAILED (inputs in build-fuzz/findings/):"
    tail -30 "$work/$t.log"
    failed=1
  fi
done
exit $failed
