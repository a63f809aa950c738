#!/usr/bin/env bash
# Builds and runs the benchmarks (bench/), prints each figure as a ratio
# against its baseline measured in the same run, and writes docs/benchmarks.md.
# Ratios: partial ordering / exact search per (cells, dimensions), mapping
# cost per event at 100 000 / 1 000 receptors, and mapping.repair_chains on /
# off (the paper's plain reading). Absolute times are shown for
# reference only: this machine is shared and noisy.
# Usage: scripts/bench.sh [--benchmark_min_time=SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/build.sh --target ratem_bench
min_time=0.2
for a in "$@"; do
  case "$a" in --benchmark_min_time=*) min_time=${a#*=} ;; esac
done
csv=$(mktemp)
err=$(mktemp)
trap 'rm -f "$csv" "$err"' EXIT
# One run per family: the CSV reporter needs the same counters in every row.
for family in BM_Observe BM_MapEvent; do
  if ! build/bench/ratem_bench --benchmark_filter="^$family/" --benchmark_min_time="$min_time" \
      --benchmark_format=csv 2>"$err" >>"$csv"; then
    cat "$err" >&2
    echo "bench: ratem_bench failed" >&2
    exit 1
  fi
done

report=$(awk -F, '
  $1 == "name" { for (i = 1; i <= NF; i++) { h = $i; gsub(/"/, "", h); col[h] = i }; next }
  /^"BM_/ {
    name = $1; gsub(/"/, "", name)
    unit = $5; ns = $4 * (unit == "us" ? 1e3 : unit == "ms" ? 1e6 : unit == "s" ? 1e9 : 1)
    if (name ~ /^BM_Observe\//) {
      split(name, p, "/"); key = p[3] "/" p[4]
      t[p[2] "/" key] = ns; keys[key] = 1
      if (p[2] == "partial") agree[key] = $(col["agree"])
    } else if (name ~ /^BM_MapEvent\//) {
      split(name, p, "/"); m[p[2] "/" p[3] "/" p[4]] = ns; kinds[p[2]] = 1
    }
  }
  END {
    print "### Clustering cost per sample: partial ordering (E7) against exact search"
    print ""
    print "| cells, dimensions | partial ns/sample | exact ns/sample | partial / exact | partial picks the exact winner |"
    print "|---|---|---|---|---|"
    nc = split("100 1000 10000", cells, " "); nd = split("24 180 361", dims, " ")
    for (i = 1; i <= nc; i++) for (j = 1; j <= nd; j++) {
      k = "cells:" cells[i] "/dim:" dims[j]; pa = t["partial/" k]; ex = t["exact/" k]
      if (pa > 0 && ex > 0) printf "| %s, %s | %.0f | %.0f | %.3f | %.0f %% |\n", cells[i], dims[j], pa, ex, pa / ex, 100 * agree[k]
    }
    print ""
    print "### Mapping cost per event"
    print ""
    print "| stream | 1 000 receptors ns/event | 100 000 receptors ns/event | 100k / 1k | repair_chains on / off, 1k | on / off, 100k |"
    print "|---|---|---|---|---|---|"
    nk = split("cycle random", ks, " ")
    for (i = 1; i <= nk; i++) {
      k = ks[i]
      a = m[k "/receptors:1000/repair:1"]; b = m[k "/receptors:100000/repair:1"]
      a0 = m[k "/receptors:1000/repair:0"]; b0 = m[k "/receptors:100000/repair:0"]
      if (a > 0 && b > 0 && a0 > 0 && b0 > 0)
        printf "| %s | %.0f | %.0f | %.3f | %.3f | %.3f |\n", k, a, b, b / a, a / a0, b / b0
    }
  }' "$csv")
echo "$report"

{
  echo "# Benchmarks"
  echo
  echo "Written by \`./scripts/bench.sh\` on $(date -u +%Y-%m-%d) ($(nproc) cores, shared machine)."
  echo "The ratios compare figures measured in the same run; absolute times are"
  echo "for orientation only. No test asserts a time."
  echo
  echo "$report"
  echo
  echo "How the figures are made: \`bench/clustering_bench.cc\` prebuilds a network"
  echo "with the given number of cells and feeds a slowly varying stream near them;"
  echo "\`bench/mapping_bench.cc\` replays a learned cycle of N events (cycle) or continues"
  echo "a random stream on a map grown to N receptors (random), with mapping.repair_chains"
  echo "on (the default) and off (the paper's plain reading; the last two columns). The last column of the"
  echo "clustering table is measured untimed after each partial run, on 200 further samples:"
  echo "how often the realtime ordering's winner is the exact nearest cell. The benchmark's"
  echo "network is dense (cells 0.8 p apart), where E7's early stop misses closer cells"
  echo "further down the order; tests/clustering checks >= 99 % on a sparser grown network."
} > docs/benchmarks.md
echo "wrote docs/benchmarks.md"
