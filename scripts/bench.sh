#!/usr/bin/env bash
# Builds and runs the benchmarks (bench/), prints each figure as a ratio
# against its baseline measured in the same run, and writes docs/benchmarks.md.
# Ratios: partial ordering / exact search per (cells, dimensions), mapping
# cost per event at 100 000 / 1 000 receptors, after 100 000 / 1 000 events of
# a stream over 10 event ids, and mapping.repair_chains on / off (the paper's
# plain reading); and the long run of the map (bench/map_longrun.cc): cost of
# its last block of events over its second, resident memory at the end over
# that after the first block. Absolute times are shown for
# reference only: this machine is shared and noisy.
# The hot path on the wire (bench/wire_probe.cc): ratemd's round trip against
# a raw UDP echo (a thread, and a process) and the LCM echo, for events and for
# 180-value samples against 1 000 cells; the lossless throughput against the
# raw echo's; the peer and status ports under a garbage flood of the sensor
# port against the quiet figures; and the interval jitter as the kernel and as
# the loop date arrivals.
# The scan_match front end (bench/places_bench.cc): its cost per scan against
# maps of 100 to 5 000 places, 180 and 1 081 beams, as a share of a 40 Hz
# lidar's period and as a ratio to the cost at 100 places.
# The session layer (wire_probe sessions): sealing and opening
# against the shared-key MAC per datagram, a handshake, and refusing Inits
# against making one, each against a MAC'd datagram of the same run.
# Usage: scripts/bench.sh [--benchmark_min_time=SECONDS] [--longrun_events=N] [--wire-only]
#        [--places-only] [--sessions-only]
# --wire-only, --places-only, --sessions-only: only those benchmarks; their
# section of docs/benchmarks.md is replaced and the rest kept.
# RATEM_BENCH_BUILD_DIR: an already configured build directory to build and
# run in instead of build/ (which scripts/build.sh configures).
set -euo pipefail
cd "$(dirname "$0")/.."

bin=${RATEM_BENCH_BUILD_DIR:-build}
if [ "$bin" = build ]; then
  ./scripts/build.sh --target ratem_bench map_longrun wire_probe places_bench ratemd
else
  cmake --build "$bin" -j "$(nproc)" --target ratem_bench map_longrun wire_probe places_bench ratemd
fi
min_time=0.2
longrun_events=1000000
wire_only=0
places_only=0
sessions_only=0
for a in "$@"; do
  case "$a" in
    --places-only) places_only=1 ;;
    --sessions-only) sessions_only=1 ;;
    --benchmark_min_time=*) min_time=${a#*=} ;;
    --longrun_events=*) longrun_events=${a#*=} ;;
    --wire-only) wire_only=1 ;;
    *) echo "bench: unknown argument $a" >&2; exit 2 ;;
  esac
done

# The wire benchmarks: each prints markdown rows.
probe="$bin/bench/wire_probe"
ratemd="$bin/daemons/ratemd"
probe_log=$(mktemp)
wire_section() {
  local lcm=""
  # The LCM echo runs in a network namespace of its own: root only.
  if [ "$(id -u)" -eq 0 ]; then lcm="--lcm"; fi
  echo "<!-- wire:begin -->"
  echo "### The hot path on the wire: round trips (3 runs of 3 000 rounds per path, 500/s)"
  echo
  echo "Each round one path in turn: the raw UDP echo in a thread of the probe, the same echo"
  echo "in a process of its own, and ratemd (event in -> activation out, to the probe as a"
  echo "peer). Ratios are against the thread echo, as in the issue; the last row of each run is"
  echo "ratemd against the echo process, which pays the same switch between processes."
  echo
  echo "Before (issue 11, on 381332b, the issue's own harness; thread echo):"
  echo
  echo "| path | p50 us | p99 us |"
  echo "|---|---|---|"
  echo "| raw UDP echo | 24-28 | 96-120 |"
  echo "| ratemd: event in -> activation out | 52-76 | 184-233 |"
  echo "| LCM echo | 131-153 | 774-891 |"
  echo
  for run in 1 2 3; do
    echo "Run $run:"
    echo
    echo "| path | p50 us | p99 us | max us | lost | p50 / echo | p99 / echo |"
    echo "|---|---|---|---|---|---|---|"
    extra=""
    if [ "$run" -eq 1 ]; then extra="$lcm"; fi
    "$probe" latency --ratemd "$ratemd" --rounds 3000 --log "$probe_log" $extra 2>/dev/null
    echo
  done
  echo "### 180-value samples against a map of 1 000 cells"
  echo
  echo "| path | p50 us | p99 us | max us | lost | p50 / echo | p99 / echo |"
  echo "|---|---|---|---|---|---|---|"
  "$probe" latency --input sample --ratemd "$ratemd" --rounds 2000 --log "$probe_log" 2>/dev/null
  echo
  echo "### Throughput: the share of events that come back, 2 s at each rate"
  echo
  echo "| events/s | raw echo | ratemd |"
  echo "|---|---|---|"
  "$probe" throughput --ratemd "$ratemd" --log "$probe_log" 2>/dev/null
  echo
  echo "### Under a 75 000/s garbage flood of the sensor port (1 000 round trips per port and phase, 200/s)"
  echo
  echo "| port | quiet p50 us | quiet p99 us | flood p50 us | flood p99 us | flood p99 / quiet p99 |"
  echo "|---|---|---|---|---|---|"
  "$probe" flood --ratemd "$ratemd" --rounds 1000 --log "$probe_log" 2>/dev/null
  echo
  echo "### Interval jitter as a share of a 100 ms interval (docs/design.md E13)"
  echo
  echo "The loop stalls 28 ms every 300 ms (the worst stall seen in a CI run); the sender runs"
  echo "under SCHED_FIFO where allowed, as the daemon tests' feeders do."
  echo
  echo "| dated | p50 | p99 | p99.9 | max |"
  echo "|---|---|---|---|---|"
  chrt_prefix=""
  if chrt -f 10 true 2>/dev/null; then chrt_prefix="chrt -f 10"; fi
  $chrt_prefix "$probe" jitter --interval-ms 100 --count 600 --stall-ms 28 2>/dev/null
  echo
  echo "Reading the round trips. The thread echo never leaves the probe's address space; the"
  echo "echo process does, and its ratio to the thread echo (the second row of each run) is the"
  echo "least any daemon in a process of its own pays on this VM. Against the echo process,"
  echo "ratemd pays one more system call on the way (it wakes in epoll_wait and then reads with"
  echo "recvmmsg, where the echo wakes inside recvfrom) and its own work: decoding, the map and"
  echo "encoding, with no heap allocation (tests/net/hot_path_alloc_test.cc). Throughput: ratemd"
  echo "reads up to 32 datagrams per recvmmsg and sends what they produce with one sendmmsg, so"
  echo "at high rates it returns more than the one-at-a-time echo; both sockets ask for the"
  echo "same 4 MiB receive buffer. Lossless means at least 99.9 % back."
  echo
  echo "How: \`bench/wire_probe.cc\` (\`wire_probe latency|throughput|flood|jitter --help\`)."
  echo "<!-- wire:end -->"
}
places_section() {
  echo "<!-- places:begin -->"
  echo "### The scan_match front end per scan (bench/places_bench.cc)"
  echo
  echo "PlaceClustering::Observe against maps of random rooms, one keyframe each (the header of"
  echo "bench/places_bench.cc says how they are made). tracked: scans that stay in the current"
  echo "place and align to it from the last offset (the common case); lost: scans of rooms the"
  echo "map has never seen, each matched without continuity to the recent winners and the"
  echo "index's 10 nearest, then founding a place that evicts the least recently used one (the"
  echo "worst case). Median of 3 runs of 200 scans. Targets (issue 26): at 2 000 places and"
  echo "1 081 beams at most a quarter of the 25 ms period; at 5 000 places at most 2x the cost"
  echo "at 100. The last column: lost scans that founded a place (the others aligned to a"
  echo "random room that looked like theirs)."
  echo
  "$bin/bench/places_bench" --scans 200 --runs 3
  echo "<!-- places:end -->"
}
sessions_section() {
  echo "<!-- sessions:begin -->"
  echo "### Sessions (issue 28) against the shared-key MAC, in one process"
  echo
  echo "Per datagram, MAC: net::Encode with the key (HMAC-SHA-512-256, crypto_auth) and Decode"
  echo "with it; session: Encode without a key, net::Sessions seals it (Send on a confirmed"
  echo "session: ChaCha20-Poly1305) and opens it (Receive), and the plaintext is decoded."
  echo "Encode and Decode are the allocation-free forms of the daemon's hot path (EncodeInto,"
  echo "DecodeInto). CPU time of the measuring thread, the mean over 20 000 datagrams (10"
  echo "slices of each path in turn), the median of 7 repetitions; each ratio is taken within a"
  echo "repetition, the range over the 7 in brackets. Measured $(date -u +%Y-%m-%d) on $(nproc) cores"
  echo "(shared machine)."
  echo
  "$bin/bench/wire_probe" sessions --repetitions 7 --iterations 20000 || return 1
  echo
  echo "The second table, each against one MAC'd heartbeat of the same repetition (the first"
  echo "row of the first table): a handshake from nothing (the initiator sends a heartbeat"
  echo "with no session: Init, Response, the heartbeat sealed, opened and decoded), split"
  echo "between the two sides; an attacker that holds an accepted key making an Init; and the"
  echo "responder refusing Inits at the default limits (50 checked per second, 5 per source):"
  echo "under load (26 Inits checked at one instant) a flood from forged addresses is"
  echo "answered with cookies; an Init over its source's rate, or of a key the port does not"
  echo "take, is dropped before any check; with its source's cookie but the budget spent it is"
  echo "dropped after the cookie's MACs; a replay of an Init already taken is refused for its"
  echo "time, before the limits and the signature check. An Init needs no signature to"
  echo "reach these refusals (a replayed or forged one costs its sender nothing): what bounds"
  echo "the daemon's cost is the budget of signature checks, and beyond it about one MAC'd"
  echo "heartbeat per Init at most."
  echo
  echo "How: \`RATEM_BENCH_BUILD_DIR=DIR ./scripts/bench.sh --sessions-only\`, DIR a Release build"
  echo "(\`cmake -S . -B DIR -DCMAKE_BUILD_TYPE=Release\`); or \`DIR/bench/wire_probe sessions\`"
  echo "(\`--repetitions N --iterations N\`)."
  echo "<!-- sessions:end -->"
}
replace_section() {  # replace_section NAME TEXT: the NAME section of docs/benchmarks.md
  if [ -f docs/benchmarks.md ] && grep -q "<!-- $1:begin -->" docs/benchmarks.md; then
    python3 - "$1" "$2" <<'PY'
import sys
p = "docs/benchmarks.md"
s = open(p).read()
a = s.index("<!-- %s:begin -->" % sys.argv[1])
b = s.index("<!-- %s:end -->" % sys.argv[1]) + len("<!-- %s:end -->" % sys.argv[1])
open(p, "w").write(s[:a] + sys.argv[2] + s[b:])
PY
  else
    printf '\n%s\n' "$2" >> docs/benchmarks.md
  fi
  echo "wrote the $1 section of docs/benchmarks.md"
}
if [ "$sessions_only" -eq 1 ]; then
  sessions=$(sessions_section)
  echo "$sessions"
  replace_section sessions "$sessions"
  exit 0
fi
if [ "$places_only" -eq 1 ]; then
  places=$(places_section)
  echo "$places"
  replace_section places "$places"
  exit 0
fi
if [ "$wire_only" -eq 1 ]; then
  wire=$(wire_section)
  rm -f "$probe_log"
  echo "$wire"
  if [ -f docs/benchmarks.md ] && grep -q '<!-- wire:begin -->' docs/benchmarks.md; then
    python3 - "$wire" <<'PY'
import sys
p = "docs/benchmarks.md"
s = open(p).read()
a = s.index("<!-- wire:begin -->")
b = s.index("<!-- wire:end -->") + len("<!-- wire:end -->")
open(p, "w").write(s[:a] + sys.argv[1] + s[b:])
PY
  else
    printf '\n%s\n' "$wire" >> docs/benchmarks.md
  fi
  echo "wrote the wire section of docs/benchmarks.md"
  exit 0
fi
csv=$(mktemp)
err=$(mktemp)
trap 'rm -f "$csv" "$err"' EXIT
# One run per family: the CSV reporter needs the same counters in every row.
for family in BM_Observe BM_FrontEnd BM_MapEvent BM_Forecast; do
  if ! "$bin"/bench/ratem_bench --benchmark_filter="^$family/" --benchmark_min_time="$min_time" \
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
    } else if (name ~ /^BM_FrontEnd\//) {
      split(name, p, "/"); fe[p[2]] = ns
    } else if (name ~ /^BM_MapEvent\//) {
      split(name, p, "/"); m[p[2] "/" p[3] "/" p[4]] = ns; kinds[p[2]] = 1
      n[p[2] "/" p[3] "/" p[4]] = $(col["receptors"])
    } else if (name ~ /^BM_Forecast\//) {
      split(name, p, "/"); fc[p[2] "/" p[3] "/" p[4]] = ns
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
    print "### Front end cost per scan (180 beams, every one within feature_range)"
    print ""
    print "| front end | ns/scan | / histogram | / one partial clustering step at 1 000 cells, 180 dimensions |"
    print "|---|---|---|---|"
    nf = split("raw sorted histogram fft pairs signed_pairs", fs, " "); ob = t["partial/cells:1000/dim:180"]
    for (i = 1; i <= nf; i++)
      if (fe[fs[i]] > 0 && fe["histogram"] > 0 && ob > 0)
        printf "| %s | %.0f | %.3f | %.3f |\n", fs[i], fe[fs[i]], fe[fs[i]] / fe["histogram"], fe[fs[i]] / ob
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
    print ""
    print "### Mapping cost per event on a random stream over 10 event ids, by the map'"'"'s age"
    print ""
    print "| repair_chains | after 1 000 events ns/event | receptors | after 100 000 events ns/event | receptors | 100k / 1k |"
    print "|---|---|---|---|---|---|"
    nr = split("1 0", rs, " ")
    for (i = 1; i <= nr; i++) {
      a = m["few/events:1000/repair:" rs[i]]; b = m["few/events:100000/repair:" rs[i]]
      if (a > 0 && b > 0)
        printf "| %s | %.0f | %.0f | %.0f | %.0f | %.3f |\n", rs[i] == 1 ? "on" : "off", a, n["few/events:1000/repair:" rs[i]], b, n["few/events:100000/repair:" rs[i]], b / a
    }
    print ""
    print "### The forecast'"'"'s cost per event (mapping.forecast_practice 10, the default, against 0)"
    print ""
    print "| stream | size | practice 10 ns/event | practice 0 ns/event | 10 / 0 |"
    print "|---|---|---|---|---|"
    nf2 = split("few/events:1000 few/events:100000 random/receptors:1000 random/receptors:100000", fk, " ")
    for (i = 1; i <= nf2; i++) {
      a = fc[fk[i] "/practice:10"]; b = fc[fk[i] "/practice:0"]
      split(fk[i], q, "/")
      if (a > 0 && b > 0) printf "| %s | %s | %.0f | %.0f | %.3f |\n", q[1], q[2], a, b, a / b
    }
  }' "$csv")
echo "$report"

# The long run prints its own markdown tables, one child process per budget.
if ! longrun=$("$bin"/bench/map_longrun --events "$longrun_events" 2>"$err"); then
  cat "$err" >&2
  echo "bench: map_longrun failed" >&2
  exit 1
fi
echo "$longrun"

wire=$(wire_section)
rm -f "$probe_log"
echo "$wire"
places=$(places_section)
echo "$places"
sessions=$(sessions_section)
echo "$sessions"

{
  echo "# Benchmarks"
  echo
  echo "Written by \`./scripts/bench.sh\` on $(date -u +%Y-%m-%d) ($(nproc) cores, shared machine)."
  echo "The ratios compare figures measured in the same run; absolute times are"
  echo "for orientation only. No test asserts a time."
  echo
  echo "$report"
  echo
  echo "$longrun"
  echo
  echo "$wire"
  echo
  echo "$sessions"
  echo
  echo "$places"
  echo
  echo "How the figures are made: \`bench/clustering_bench.cc\` prebuilds a network"
  echo "with the given number of cells and feeds a slowly varying stream near them;"
  echo "\`bench/mapping_bench.cc\` replays a learned cycle of N events (cycle) or continues"
  echo "a random stream on a map grown to N receptors (random), with mapping.repair_chains"
  echo "on (the default) and off (the paper's plain reading; the last two columns); for these,"
  echo "mapping.max_receptors and max_edges are raised above N. Its third table continues a random"
  echo "stream over 10 event ids (consecutive ones differ, one a second +-5 %, default budgets) on a"
  echo "map that has seen 1 000 or 100 000 events of it: receptors piling up on few ids would make"
  echo "the last column grow. The forecast table runs the few and random streams with"
  echo "mapping.forecast_practice 10 and 0 (E15's event only; docs/design.md 3e)."
  echo "\`bench/map_longrun.cc\` runs such a stream for $longrun_events events,"
  echo "once with the default budgets and once with both 10x larger, each in a process of its own,"
  echo "in 10 blocks: map size, removal counters, VmRSS and ns/event (wall and CPU time) after each"
  echo "block; its evictions column shows whether a budget was reached at all. The last column of"
  echo "the clustering table is measured untimed after each partial run, on 200 further samples:"
  echo "how often the realtime ordering's winner is the exact nearest cell. The benchmark's"
  echo "network is dense (cells 0.8 p apart), where E7's literal early stop missed closer cells"
  echo "further down the order (2-26 % at 1 000 cells, 0 % at 10 000, before issue 11); the scan"
  echo "order is now kept by a triangle-inequality bound that proves the m closest cells exact"
  echo "(docs/design.md E7); tests/clustering compares it with a brute-force ranking."
} > docs/benchmarks.md
echo "wrote docs/benchmarks.md"
