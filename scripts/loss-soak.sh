#!/usr/bin/env bash
# Loss soak (not a CI test). Run as root: it makes its own
# network namespaces (ratem-soak-<pid>-br with a bridge, ratem-soak-<pid>-1
# and -2 for the hosts of daemons A and B, addresses in 10.213.x.0/24), all
# removed on exit, and drops datagrams on the daemons' peer port with nft
# (numgen random), in both directions. It measures
#   (a) the paper's bifurcation (B sees each event 0.3 intervals after A),
#       lossless and at --path-loss % (20): the lagging modality B's
#       hits/predictions with and without loss; target: within 3 points;
#   (b) at --soak-loss % (30) for --seconds N (300), the daemons idle
#       (heartbeats only, the hardest case for liveness; --soak-feed streams
#       the bifurcation meanwhile, as a moving robot would), that neither
#       ever reports the other not alive: ratemctl status --json every
#       second, and "not alive" in the daemons' logs.
# Prints a table; exits 0 when both targets are met, 1 when not, 2 on bad use.
#
# Usage: scripts/loss-soak.sh [--seconds N] [--path-loss PCT] [--soak-loss PCT]
#                             [--events N] [--interval S] [--seed N] [--soak-feed]
#                             [--keep-logs]
# Environment: BUILD (default build): binaries from $BUILD/daemons/.
# RATEM_DAEMON_FLAGS: extra ratemd flags, split on spaces. The daemons listen
# on the hosts' addresses, off loopback, so they need a key: by default the
# script makes one (ratemctl keygen) and passes "--net.key_file=K
# --input.key_file=K" (and --key-file K to ratem-feed). Set the variable to,
# e.g., "--net.allow_unauthenticated=true --input.allow_unauthenticated=true"
# to run without.
set -euo pipefail

seconds=300
path_loss=20
soak_loss=30
events=1000
interval=0.1
seed=1
keep_logs=0
soak_feed=0
usage() {
  sed -n '/^# Usage:/,/^# Environment/p' "$0" | sed 's/^# \{0,1\}//' | sed '$d' >&2
  exit "${1:-2}"
}
need_value() {
  if [ $# -lt 2 ] || [ -z "$2" ]; then
    echo "loss-soak: $1 needs a value" >&2
    exit 2
  fi
}
while [ $# -gt 0 ]; do
  case $1 in
    --seconds) need_value "$@"; seconds=$2; shift 2 ;;
    --path-loss) need_value "$@"; path_loss=$2; shift 2 ;;
    --soak-loss) need_value "$@"; soak_loss=$2; shift 2 ;;
    --events) need_value "$@"; events=$2; shift 2 ;;
    --interval) need_value "$@"; interval=$2; shift 2 ;;
    --seed) need_value "$@"; seed=$2; shift 2 ;;
    --keep-logs) keep_logs=1; shift ;;
    --soak-feed) soak_feed=1; shift ;;
    -h|--help) usage 0 ;;
    *) echo "loss-soak: unknown argument $1" >&2; usage ;;
  esac
done
for v in seconds path_loss soak_loss events seed; do
  [[ ${!v} =~ ^[0-9]+$ ]] || { echo "loss-soak: --${v//_/-} must be a whole number" >&2; exit 2; }
done
[[ $interval =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "loss-soak: --interval must be seconds" >&2; exit 2; }
if [ "$path_loss" -gt 100 ] || [ "$soak_loss" -gt 100 ]; then
  echo "loss-soak: a loss is a percentage 0..100" >&2
  exit 2
fi
[ "$events" -gt 300 ] || { echo "loss-soak: --events must exceed the warm-up, 300" >&2; exit 2; }

cd "$(dirname "$0")/.."
build=${BUILD:-build}
bin="$build/daemons"
for b in ratemd ratemctl ratem-feed ratem-sim; do
  [ -x "$bin/$b" ] || { echo "loss-soak: $bin/$b not found (build first, or set BUILD)" >&2; exit 2; }
done
bin=$(cd "$bin" && pwd)
[ "$(id -u)" -eq 0 ] || { echo "loss-soak: run as root (network namespaces, nft)" >&2; exit 2; }
for t in ip nft; do
  command -v "$t" >/dev/null || { echo "loss-soak: $t not found (scripts/deps.sh)" >&2; exit 2; }
done

prefix="ratem-soak-$$"
subnet="10.213.$(($$ % 200 + 20))"
peer_port=7500 status_port=7501 input_port=7502
work=$(mktemp -d "/tmp/$prefix.XXXXXX")
# As shipped: the daemons and the feeder share a key (ratemctl keygen), unless
# RATEM_DAEMON_FLAGS says otherwise.
"$bin/ratemctl" keygen "$work/ratem.key" 2>/dev/null
read -r -a daemon_flags <<<"${RATEM_DAEMON_FLAGS---net.key_file=$work/ratem.key --input.key_file=$work/ratem.key}"
feed_key=()
for f in "${daemon_flags[@]}"; do
  case $f in --input.key_file=*) feed_key=(--key-file "${f#*=}") ;; esac
done
namespaces=()
pids=()

cleanup() {
  local ns
  stop_daemons
  for ns in "${namespaces[@]}"; do
    ip netns delete "$ns" 2>/dev/null || true
  done
  if [ "$keep_logs" -eq 1 ]; then
    echo "logs kept in $work" >&2
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

ns() { echo "$prefix-$1"; }
address() { echo "$subnet.$1"; }
in_ns() { local n=$1; shift; ip netns exec "$(ns "$n")" "$@"; }

make_ns() {
  ip netns add "$1"
  namespaces+=("$1")
}

# The bridge namespace and one namespace per host, as tests/daemons/netns_test.cc.
make_ns "$(ns br)"
ip -n "$(ns br)" link add br0 type bridge
ip -n "$(ns br)" link set br0 up
ip -n "$(ns br)" addr add "$(address 254)/24" dev br0
for h in 1 2; do
  make_ns "$(ns $h)"
  ip -n "$(ns br)" link add "port$h" type veth peer name "eth$h"
  ip -n "$(ns br)" link set "eth$h" netns "$(ns $h)"
  ip -n "$(ns br)" link set "port$h" master br0 up
  ip -n "$(ns $h)" addr add "$(address $h)/24" dev "eth$h"
  ip -n "$(ns $h)" link set "eth$h" up
  ip -n "$(ns $h)" link set lo up
done

realtime=()
feeder_rt=()
if chrt -f 1 true 2>/dev/null; then
  realtime=(--realtime.priority=20)
  feeder_rt=(chrt -f 10)
fi

# Drops PCT % of the datagrams arriving on host H's peer port (0: no rule).
set_loss() {
  local h=$1 pct=$2
  in_ns "$h" nft delete table inet ratem_soak 2>/dev/null || true
  [ "$pct" -gt 0 ] || return 0
  in_ns "$h" nft add table inet ratem_soak
  in_ns "$h" nft add chain inet ratem_soak input '{ type filter hook input priority 0; policy accept; }'
  in_ns "$h" nft add rule inet ratem_soak input udp dport "$peer_port" numgen random mod 100 '<' "$pct" counter drop
}
# Datagrams the rule of host H dropped so far.
dropped() {
  local n
  n=$(in_ns "$1" nft list table inet ratem_soak 2>/dev/null | sed -n 's/.*counter packets \([0-9]*\).*/\1/p' | head -1)
  echo "${n:-0}"
}

# Starts ratemd NAME on host H (the other host's daemon is its peer), logging
# to $work/RUN-NAME.log; extra flags after the first three arguments. Not
# through in_ns: $! must be ratemd itself (ip netns exec execs it), not a
# subshell, so that the TERM of stop_daemons reaches it.
start_daemon() {
  local run=$1 name=$2 h=$3 other
  shift 3
  other=$((3 - h))
  ip netns exec "$(ns "$h")" "$bin/ratemd" --node.name="$name" \
    --net.listen="$(address "$h"):$peer_port" --net.peers="$(address $other):$peer_port" \
    --status.listen="127.0.0.1:$status_port" --input.listen="$(address "$h"):$input_port" \
    --log-level=debug "${realtime[@]}" "${daemon_flags[@]}" "$@" \
    >"$work/$run-$name.log" 2>&1 &
  pids+=($!)
}

# ratemctl status --json of host H's daemon on one line; empty if no answer.
status() {
  in_ns "$1" "$bin/ratemctl" status --target "127.0.0.1:$status_port" --json --timeout-ms 500 2>/dev/null || true
}
# A top-level number of a status line (the peers' entries have other keys).
field() { grep -o "\"$2\":[-0-9.e+]*" <<<"$1" | head -1 | cut -d: -f2-; }  # the first: by_source repeats "hits"
# A number of the one peer entry of a status line.
peer_field() { sed -n "s/.*\"peers\":\[.*\"$2\":\([-0-9.e+]*\).*/\1/p" <<<"$1" | head -1; }
alive() { grep -q '"alive":true' <<<"$1"; }

# Waits up to 10 s until both daemons (fresh ones: no event taken yet, still
# running) list each other alive.
wait_alive() {
  local p s1 s2
  for _ in $(seq 100); do
    for p in "${pids[@]}"; do
      kill -0 "$p" 2>/dev/null || return 1
    done
    s1=$(status 1)
    s2=$(status 2)
    if alive "$s1" && alive "$s2"; then
      [ "$(field "$s1" events_in)" = 0 ] && [ "$(field "$s2" events_in)" = 0 ] && return 0
      return 1
    fi
    sleep 0.1
  done
  return 1
}

stop_daemons() {
  local p
  for p in "${pids[@]}"; do
    kill -TERM "$p" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    wait "$p" 2>/dev/null || true
  done
  pids=()
}

fail_start() {
  echo "loss-soak: the daemons did not start afresh or did not find each other; their logs:" >&2
  tail -n 20 "$work"/"$1"-*.log >&2
  exit 1
}

ratio() { awk -v h="$1" -v p="$2" 'BEGIN { if (p > 0) printf "%.4f", h / p; else print "nan" }'; }

# --- (a) the bifurcation, lossless and at path_loss % ---------------------
"$bin/ratem-sim" --scenario bifurcation --events "$events" --seed "$seed" --warmup 300 \
  --trace "$work/trace.csv" >"$work/sim.txt"
cut -d, -f1-3 "$work/trace.csv" >"$work/bifurcation.csv"
t_pmax=$(awk -v i="$interval" 'BEGIN { printf "%g", 0.2 * i }')  # the tests' precision floor
speed=$(awk -v i="$interval" 'BEGIN { printf "%g", 1 / i }')

declare -A rate_a rate_b from_a lost_a drops flaps
for loss in 0 "$path_loss"; do
  run="path$loss"
  start_daemon "$run" A 1 --mapping.t_pmax_s="$t_pmax" --node.warmup=300
  start_daemon "$run" B 2 --mapping.t_pmax_s="$t_pmax" --node.warmup=300
  wait_alive || fail_start "$run"
  set_loss 1 "$loss"
  set_loss 2 "$loss"
  echo "loss-soak: bifurcation, $events events every $interval s, $loss % loss ..." >&2
  in_ns br "${feeder_rt[@]}" "$bin/ratem-feed" "${feed_key[@]}" --events "$work/bifurcation.csv" --speed "$speed" \
    --to "A=$(address 1):$input_port" --to "B=$(address 2):$input_port" >"$work/$run-feed.log" 2>&1 ||
    { echo "loss-soak: ratem-feed failed:" >&2; cat "$work/$run-feed.log" >&2; exit 1; }
  sleep 0.5
  sa=$(status 1)
  sb=$(status 2)
  rate_a[$loss]=$(ratio "$(field "$sa" hits)" "$(field "$sa" predictions)")
  rate_b[$loss]=$(ratio "$(field "$sb" hits)" "$(field "$sb" predictions)")
  from_a[$loss]=$(peer_field "$sb" activations_received)
  lost_a[$loss]=$(peer_field "$sb" datagrams_lost)
  drops[$loss]=$(($(dropped 1) + $(dropped 2)))
  flaps[$loss]=$(cat "$work/$run"-[AB].log | grep -c "not alive" || true)
  stop_daemons
  set_loss 1 0
  set_loss 2 0
done
difference=$(awk -v a="${rate_b[0]}" -v b="${rate_b[$path_loss]}" 'BEGIN { printf "%+.1f", 100 * (b - a) }')
path_ok=$(awk -v d="$difference" 'BEGIN { print (d >= -3 && d <= 3) ? "yes" : "no" }')

# --- (b) soak_loss % for $seconds s, idle ------------------------------------
run="soak"
start_daemon "$run" A 1
start_daemon "$run" B 2
wait_alive || fail_start "$run"
set_loss 1 "$soak_loss"
set_loss 2 "$soak_loss"
mode="idle daemons"
if [ "$soak_feed" -eq 1 ]; then
  mode="the bifurcation streaming"
  n=$(awk -v s="$seconds" -v i="$interval" 'BEGIN { printf "%d", s / i + 1 }')
  "$bin/ratem-sim" --scenario bifurcation --events "$n" --seed "$seed" --trace "$work/soak-trace.csv" >/dev/null
  cut -d, -f1-3 "$work/soak-trace.csv" >"$work/soak.csv"
  ip netns exec "$(ns br)" "${feeder_rt[@]}" "$bin/ratem-feed" "${feed_key[@]}" --events "$work/soak.csv" \
    --speed "$speed" --to "A=$(address 1):$input_port" --to "B=$(address 2):$input_port" \
    >"$work/soak-feed.log" 2>&1 &
  pids+=($!)
fi
echo "loss-soak: $soak_loss % loss for $seconds s, $mode, polling both daemons every second ..." >&2
polls=0 not_alive=0 silent=0
end=$((SECONDS + seconds))
while [ "$SECONDS" -lt "$end" ]; do
  for h in 1 2; do
    s=$(status "$h")
    polls=$((polls + 1))
    if [ -z "$s" ]; then
      silent=$((silent + 1))
    elif ! alive "$s"; then
      not_alive=$((not_alive + 1))
      echo "loss-soak: $(date +%T) host $h lists its peer not alive: $s" >&2
    fi
  done
  sleep 1
done
soak_drops=$(($(dropped 1) + $(dropped 2)))
sa=$(status 1)
sb=$(status 2)
la=$(peer_field "$sa" datagrams_lost)
lb=$(peer_field "$sb" datagrams_lost)
lost_soak=$((${la:-0} + ${lb:-0}))
stop_daemons
log_lines=$(cat "$work/$run"-[AB].log | grep -c "not alive" || true)
soak_ok=no
[ "$not_alive" -eq 0 ] && [ "$log_lines" -eq 0 ] && soak_ok=yes

# --- the table -------------------------------------------------------------
# The liveness timing in use: ratemd's defaults unless RATEM_DAEMON_FLAGS sets it.
"$bin/ratemd" --print-keys >"$work/keys" 2>/dev/null || true
heartbeat=$(sed -n 's/^net.heartbeat_ms = \([0-9]*\).*/\1/p' "$work/keys")
timeout=$(sed -n 's/^net.peer_timeout_ms = \([0-9]*\).*/\1/p' "$work/keys")
for f in "${daemon_flags[@]}"; do
  case $f in
    --net.heartbeat_ms=*) heartbeat=${f#*=} ;;
    --net.peer_timeout_ms=*) timeout=${f#*=} ;;
  esac
done
sim_b=$(awk '$1 == "B" { print $6 }' "$work/sim.txt" | head -1)  # its hits/pred column
echo
echo "loss soak: namespaces $prefix-*, nft drop on UDP port $peer_port of both hosts (both directions)"
echo "(a) bifurcation, $events events every $interval s, warm-up 300, t_pmax $t_pmax s, SCHED_FIFO $([ ${#realtime[@]} -gt 0 ] && echo on || echo off)"
printf "  %-34s %12s %12s %12s\n" "" "lossless" "$path_loss % loss" "difference"
printf "  %-34s %12s %12s %12s\n" "B (lagging) hits/predictions" "${rate_b[0]}" "${rate_b[$path_loss]}" "$difference points"
printf "  %-34s %12s %12s\n" "A hits/predictions" "${rate_a[0]}" "${rate_a[$path_loss]}"
printf "  %-34s %12s %12s\n" "B: activations received from A" "${from_a[0]}" "${from_a[$path_loss]}"
printf "  %-34s %12s %12s\n" "B: datagrams lost from A" "${lost_a[0]}" "${lost_a[$path_loss]}"
printf "  %-34s %12s %12s\n" "datagrams nft dropped" "${drops[0]}" "${drops[$path_loss]}"
printf "  %-34s %12s %12s\n" "\"not alive\" in the logs" "${flaps[0]}" "${flaps[$path_loss]}"
echo "  target: B within 3 points of lossless: $path_ok   (ratem-sim, virtual time, lossless: ${sim_b:-n/a})"
echo "(b) $soak_loss % loss for $seconds s, $mode, heartbeat ${heartbeat:-?} ms, peer timeout ${timeout:-?} ms"
printf "  %-34s %12s\n" "status polls (both daemons)" "$polls"
printf "  %-34s %12s\n" "polls listing the peer not alive" "$not_alive"
printf "  %-34s %12s\n" "polls unanswered" "$silent"
printf "  %-34s %12s\n" "\"not alive\" in the logs" "$log_lines"
printf "  %-34s %12s\n" "datagrams nft dropped" "$soak_drops"
printf "  %-34s %12s\n" "datagrams lost (sequence gaps)" "$lost_soak"
echo "  target: never reported not alive: $soak_ok"
[ "$path_ok" = yes ] && [ "$soak_ok" = yes ]
