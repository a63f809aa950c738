#!/usr/bin/env bash
# The main job: builds ratem, starts three ratemd daemons on loopback (laser,
# sonar and an external laser, from config/), feeds them with ratem-world's
# simulated robot, shows their live status while it runs, then stops them
# and writes a summary and plots to out/run-<time>/.
# Usage: scripts/run.sh [--duration VIRTUAL_SECONDS] [--speed X] [--seed N]
set -euo pipefail
cd "$(dirname "$0")/.."

duration=720  # virtual seconds of the world: about ten passes through it
speed=6       # virtual time runs this many times faster than real time
seed=1
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration=$2; shift 2 ;;
    --speed) speed=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    *) echo "run.sh: unknown argument $1 (use --duration, --speed, --seed)" >&2; exit 2 ;;
  esac
done

./scripts/build.sh --target ratemd ratemctl ratem-world ratem-sim
bin=build/daemons
run=$PWD/out/run-$(date -u +%Y%m%dT%H%M%S)
mkdir -p "$run"
modalities=(laser sonar external)
# Every daemon, the world (the feeder) and the listeners have an identity of
# their own, made once in out/keys, the daemons' state directory: the configs
# name laser.id and the others' .pub there (README "Keys for three hosts").
keys=$PWD/out/keys
mkdir -p "$keys"
chmod 700 "$keys"
for who in "${modalities[@]}" feeder listener; do
  [ -f "$keys/$who.id" ] || "$bin/ratemctl" keygen --identity "$who" "$keys/$who.id" >/dev/null
done
accept=()
for m in "${modalities[@]}"; do accept+=(--accept "$keys/$m.id.pub"); done
declare -A status_port=([laser]=7511 [sonar]=7521 [external]=7531)
declare -A input_port=([laser]=7512 [sonar]=7522 [external]=7532)
# The world stamps every sample with its virtual time (--with-time) and the
# daemons date inputs by it (input.use_sample_time): the map learns the
# world's timing, not this host's scheduling, at any --speed, and the results
# line up with the world's poses for the map pictures.
results_port=7590  # every daemon's output.to: ratemctl listen prints their results here
json_port=7591     # and as JSON lines, for ratemctl map
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

# The external laser sees the robot rarely (about 40 events in 720 s): it is
# scored after 10 events, the others after 100.
declare -A warmup=([laser]=100 [sonar]=100 [external]=10)
for m in "${modalities[@]}"; do
  "$bin/ratemd" --config "config/$m.toml" --state-dir "$keys" --snapshot.path="$run/$m.snp" \
    --output.to="127.0.0.1:$results_port" \
    --output.to="127.0.0.1:$json_port" --input.use_sample_time=true --node.warmup=${warmup[$m]} \
    >"$run/$m.log" 2>&1 &
  pids+=($!)
done
# The results the daemons publish, one line per event (ratemctl listen).
"$bin/ratemctl" listen "127.0.0.1:$results_port" --identity "$keys/listener.id" "${accept[@]}" \
  >"$run/results.txt" 2>"$run/listen.log" &
pids+=($!)
"$bin/ratemctl" listen --json "127.0.0.1:$json_port" --identity "$keys/listener.id" "${accept[@]}" \
  >"$run/results.jsonl" 2>>"$run/listen.log" &
pids+=($!)
targets=()
for m in "${modalities[@]}"; do targets+=(--target "127.0.0.1:${status_port[$m]}"); done
for _ in $(seq 50); do
  "$bin/ratemctl" watch --count 1 "${targets[@]}" >/dev/null 2>&1 && break
  sleep 0.1
done

echo "== ratem: three daemons on loopback, fed by ratem-world (seed $seed, ${duration} s of"
echo "   virtual time at ${speed}x: about $(( duration / speed )) s); output in $run"
"$bin/ratem-world" --seed "$seed" --duration "$duration" --speed "$speed" \
  --identity "$keys/feeder.id" "${accept[@]}" \
  --to laser=127.0.0.1:${input_port[laser]} --to sonar=127.0.0.1:${input_port[sonar]} \
  --to external=127.0.0.1:${input_port[external]} --with-time --poses "$run/poses.csv" \
  --walls "$run/walls.csv" >"$run/world.log" 2>&1 &
world=$!
pids+=($world)

field() {  # field NAME JSON: a number or boolean of ratemctl's JSON (the first such key: by_source repeats "hits")
  grep -o "\"$1\":[^,}]*" <<<"$2" | head -1 | cut -d: -f2-
}
echo "t_s,modality,h,hits,predictions,receptors,cross_edges,recognised,peers_alive" >"$run/status.csv"
start=$(date +%s.%N)
while kill -0 "$world" 2>/dev/null; do
  sleep 3
  now=$(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN { printf "%.1f", n - s }')
  for m in "${modalities[@]}"; do
    j=$("$bin/ratemctl" status --json --target "127.0.0.1:${status_port[$m]}" 2>/dev/null) || continue
    alive=$(grep -o '"alive":true' <<<"$j" | wc -l)
    echo "$now,$m,$(field h "$j"),$(field hits "$j"),$(field predictions "$j"),$(field receptors "$j"),$(field cross_edges "$j"),$(field recognised "$j"),$alive" >>"$run/status.csv"
  done
  echo "-- ${now} s  ($(tail -1 "$run/world.log" 2>/dev/null | cut -c1-100))"
  "$bin/ratemctl" watch --count 1 "${targets[@]}" || true
  echo "   last result of each (ratemctl listen 127.0.0.1:$results_port):"
  for m in "${modalities[@]}"; do
    line=$(grep "^$m " "$run/results.txt" | tail -1 || true)
    echo "   ${line:-$m: none yet}"
  done
done
wait "$world" || { echo "ratem-world failed:"; cat "$run/world.log"; exit 1; }

echo
echo "== summary (paper, figure 3: 50-60 % correct predictions among hundreds of receptors)"
echo "   (coverage: predictions / scored events; event-acc: scored events whose forecast named the right next event / scored events)"
printf '%-9s %7s %7s %9s %6s %9s %8s %9s %7s %6s %8s\n' modality events cells receptors cross hits/pred coverage event-acc H peers p99_us
for m in "${modalities[@]}"; do
  j=$("$bin/ratemctl" status --json --target "127.0.0.1:${status_port[$m]}")
  echo "$j" >"$run/$m.status.json"
  awk -v m="$m" -v e="$(field events_in "$j")" -v c="$(field cells "$j")" -v r="$(field receptors "$j")" \
      -v x="$(field cross_edges "$j")" -v h="$(field hits "$j")" -v p="$(field predictions "$j")" \
      -v cov="$(field coverage "$j")" -v acc="$(field event_accuracy "$j")" \
      -v H="$(field h "$j")" -v a="$(grep -o '"alive":true' <<<"$j" | wc -l)" \
      -v l="$(field latency_p99_us "$j")" \
      'BEGIN { printf "%-9s %7d %7d %9d %6d %9.3f %8.3f %9.3f %7.3f %6d %8.0f\n", m, e, c, r, x, (p > 0 ? h / p : 0), cov, acc, H, a, l }'
done

# Does the map stop growing? Receptors added over the first and the last
# quarter-run (240 virtual seconds of the default 720), from status.csv.
window=$(awk -v d="$duration" -v s="$speed" 'BEGIN { w = d / 3; if (w > 240) w = 240; printf "%.1f", w / s }')
for m in "${modalities[@]}"; do
  awk -F, -v m="$m" -v w="$window" -v speed="$speed" '
    $2 == m { t[n] = $1; r[n] = $6; n++ }
    END {
      if (n < 2) exit
      first = 0; last = 0
      for (i = 0; i < n; i++) {
        if (t[i] <= t[0] + w) first = r[i] - r[0]
        if (t[i] >= t[n - 1] - w && !found) { last = r[n - 1] - r[i]; found = 1 }
      }
      ratio = first > 0 ? last / first : 0
      printf "   %s receptors: +%d over the first %.0f virtual s, +%d over the last %.0f (%.2f of the first)\n",
        m, first, w * speed, last, w * speed, ratio
    }' "$run/status.csv"
done

for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
wait 2>/dev/null || true
pids=()

if command -v gnuplot >/dev/null; then
  for m in "${modalities[@]}"; do
    awk -F, -v m="$m" '$2 == m { print $1, $3, $6 }' "$run/status.csv" >"$run/status-$m.dat"
  done
  gnuplot <<GP
set terminal pngcairo size 1100,700 font 'Sans,10'
set output '$run/status.png'
set multiplot layout 2,1 title 'ratem: three daemons fed by ratem-world (wall-clock time, ${speed}x)'
set ylabel 'H(t), last 100 events'
set yrange [0:1]
set key top left
plot for [m in "${modalities[*]}"] '$run/status-'.m.'.dat' using 1:2 with lines lw 2 title m
set ylabel 'receptors'
set yrange [*:*]
set xlabel 'seconds since the world started'
plot for [m in "${modalities[*]}"] '$run/status-'.m.'.dat' using 1:3 with lines lw 2 title m
unset multiplot
GP
  echo "plot: $run/status.png"
fi
# Pictures of the learned maps: each receptor at the mean pose of the robot
# when it won, over the world's walls (ratemctl map).
for m in "${modalities[@]}"; do
  if "$bin/ratemctl" map "$run/$m.snp" --poses "$run/poses.csv" --results "$run/results.jsonl" \
    --walls "$run/walls.csv" --dot "$run/map-$m.dot" --png "$run/map-$m.png" 2>>"$run/map.log"; then
    echo "map: $run/map-$m.png ($(tail -1 "$run/map.log" | sed 's/^ratemctl map: //'))"
  else
    echo "map of $m failed: $(tail -1 "$run/map.log")"
  fi
done
echo "logs, snapshots and status: $run"
