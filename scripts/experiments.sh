#!/usr/bin/env bash
# Reproduces every figure of docs/results.md, in virtual time, and rewrites it:
# the paper's simulated experiments (5-1); the convergence of the map (random
# stream, uneven intervals, repeated events, ratem-world over an hour); the
# physical experiment (figure 3) on ratem-world with and without the external
# sensor; and the recorded logs (UCI sonar, Radish intel and ACES lasers)
# against a first-order Markov predictor and exact-nearest-neighbour
# clustering. Plots go to docs/plots/.
# Usage: scripts/experiments.sh   (about five minutes)
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/build.sh --target ratem-sim ratem-world >/dev/null
sim=build/daemons/ratem-sim
world=build/daemons/ratem-world
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
plots=docs/plots
mkdir -p "$plots"

rows() {  # one JSON object per modality per line
  sed 's/.*"modalities":\[//; s/\]}$//; s/},{/}\n{/g'
}
get() {  # get FIELD LINE
  sed -n "s/.*\"$1\":\"\{0,1\}\([^,}\"]*\).*/\1/p" <<<"$2"
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.3f", a / b; else printf "-" }'; }
growth() { awk -v a="$1" -v b="$2" 'BEGIN { if (a > 0) printf "%+.1f %%", 100 * (b / a - 1); else printf "-" }'; }
short() { cut -c1-5; }
progress() { echo "experiments: $*" >&2; }

# events files: a cycle of 10 whose intervals alternate 0.15 s and 2.0 s, and
# cycles with repeated events, 1 s apart; every interval varies by +-5 %.
uneven() {  # uneven SEED FILE
  awk -v seed="$1" 'BEGIN { srand(seed); print "t,modality,event"; t = 0
    for (i = 0; i < 3000; i++) { k = i % 10; printf "%.6f,A,%d\n", t, k
      t += (k % 2 == 0 ? 0.15 : 2.0) * (1 + 0.05 * (2 * rand() - 1)) } }' >"$2"
}
repeated() {  # repeated SEED "PATTERN" FILE
  awk -v seed="$1" -v pattern="$2" 'BEGIN { srand(seed); n = split(pattern, p, " ")
    print "t,modality,event"; t = 0
    for (i = 0; i < 400; i++) { printf "%.6f,A,%d\n", t, p[i % n + 1]
      t += 1.0 * (1 + 0.05 * (2 * rand() - 1)) } }' >"$3"
}

out=$work/results.md
{
echo "# Results"
echo
echo "Every figure below was measured by \`./scripts/experiments.sh\` (virtual time, deterministic"
echo "for the seeds shown) on $(date -u +%Y-%m-%d); rerun it to reproduce the tables and plots."
echo "hits/pred is the paper's H: the share of predictions that named the exact next receptor."
echo "coverage is the share of scored events at which a prediction stood; event-acc the share of"
echo "scored events whose prediction named the right next event (so a node that seldom predicts"
echo "cannot look good), the level at which a first-order Markov predictor (markov, over the same"
echo "scored events) can be compared. The columns \"381332b\" were measured once with the build of"
echo "that commit (before the map was bounded) on the same inputs; they are not rerun."
echo
echo "## 1. Simulated experiments (paper 5-1)"
echo
echo "| experiment | seed | modality | hits/pred | coverage | event-acc | receptors | paper |"
echo "|---|---|---|---|---|---|---|---|"
progress "paper's simulated experiments"
for scenario in random predictable bifurcation; do
  case $scenario in random) w=1000 ;; predictable) w=30 ;; bifurcation) w=500 ;; esac
  for seed in 1 2 3; do
    "$sim" --scenario $scenario --seed $seed --warmup $w --json | rows | while read -r line; do
      name=$(get name "$line")
      case $scenario/$name in
        random/*) paper="about 10 %" ;; predictable/*) paper="approaching 100 %" ;;
        bifurcation/A) paper="95 %" ;; *) paper="100 %" ;;
      esac
      echo "| $scenario (warm-up $w) | $seed | $name | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $(get event_accuracy "$line" | short) | $(get receptors "$line") | $paper |"
    done
  done
done
"$sim" --scenario random --seed 1 --trace "$work/random.csv" >/dev/null
"$sim" --scenario predictable --seed 1 --events 300 --trace "$work/predictable.csv" >/dev/null
"$sim" --scenario bifurcation --seed 1 --trace "$work/bifurcation.csv" >/dev/null
./scripts/plot-trace.sh "$work/random.csv" "$plots/fig1-random.png" "random sequence of 10 events (figure 1, top)" >/dev/null
./scripts/plot-trace.sh "$work/predictable.csv" "$plots/fig1-predictable.png" "predictable cycle of 10 events (figure 1, bottom)" 20 >/dev/null
./scripts/plot-trace.sh "$work/bifurcation.csv" "$plots/fig2-bifurcation.png" "bifurcation, B 0.3 intervals behind A (figure 2)" >/dev/null
echo
echo "381332b: random 0.103-0.135 hits/pred with 900-907 receptors, predictable 1.000 with 11,"
echo "bifurcation A 0.943-0.950 and B 1.000 with 13 (coverage was not measured then)."
echo
echo "![figure 1, random](plots/fig1-random.png)"
echo "![figure 1, predictable](plots/fig1-predictable.png)"
echo "![figure 2](plots/fig2-bifurcation.png)"
echo
echo "## 2. A map that converges"
echo
echo "### Random stream (10 events, consecutive ones differ; seed 1)"
echo
echo "| events | receptors | internal edges | receptors removed | merges | 381332b receptors | 381332b edges |"
echo "|---|---|---|---|---|---|---|"
progress "random stream"
declare -A old_receptors=([1000]=412 [3000]=900 [10000]=2468 [30000]=7080 [100000]="-")
declare -A old_edges=([1000]=1708 [3000]=6532 [10000]=42856 [30000]=334039 [100000]="-")
for n in 1000 3000 10000 30000 100000; do
  line=$("$sim" --scenario random --seed 1 --events $n --json | rows)
  echo "| $n | $(get receptors "$line") | $(get internal_edges "$line") | $(get receptors_removed "$line") | $(get merges "$line") | ${old_receptors[$n]} | ${old_edges[$n]} |"
done
echo
echo "Target: receptors and edges reach a plateau. The run over 10^6 events, with the default"
echo "budgets and with budgets 10x larger, resident memory and the cost per event of each 10^5"
echo "block, is a benchmark: docs/benchmarks.md (\`./scripts/bench.sh\`), section \"Long run\"."
echo
echo "### A cycle with uneven intervals, and repeated events"
echo
echo "The cycle 0..9 with intervals alternating 0.15 s and 2.0 s (+-5 %), 3000 events, warm-up"
echo "500; the cycles \`0 1 1 2\` and \`5 5 5 6\` at 1 s (+-5 %), 400 events, warm-up 100."
echo
echo "| stream | seed | receptors | hits/pred | coverage | 381332b receptors | 381332b hits/pred | target |"
echo "|---|---|---|---|---|---|---|---|"
progress "uneven intervals and repeated events"
declare -A old_uneven=([1]="61 0.888" [2]="44 0.886" [3]="59 0.870")
declare -A old_rep=(["0 1 1 2"]="301 0.000" ["5 5 5 6"]="400 -")
for seed in 1 2 3; do
  uneven $seed "$work/uneven$seed.csv"
  line=$("$sim" --events-file "$work/uneven$seed.csv" --warmup 500 --json | rows)
  set -- ${old_uneven[$seed]}
  echo "| uneven cycle | $seed | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $1 | $2 | <= 15 receptors, >= 0.98 |"
done
for pattern in "0 1 1 2" "5 5 5 6"; do
  for seed in 1 2 3; do
    repeated $seed "$pattern" "$work/rep.csv"
    line=$("$sim" --events-file "$work/rep.csv" --warmup 100 --json | rows)
    set -- ${old_rep[$pattern]}
    echo "| \`$pattern\` | $seed | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $1 | $2 | <= 6 receptors, >= 0.98 |"
  done
done
echo
echo "381332b on the same streams: the repeated cycles made a receptor at nearly every event; \`5 5 5 6\`"
echo "made no prediction at all (hits/pred \"-\"), \`0 1 1 2\` 75 predictions, none right."
echo
echo "### ratem-world over an hour"
echo
echo "ratem-world, seeds 1-3, 3600 s of virtual time (about 50 passes of the robot through four"
echo "rooms and a corridor), the settings of section 3 below. Growth is over the last 1200 s (the"
echo "same seed's run of 2400 s is the same world up to then)."
echo
echo "| seed | modality | cells at 2400 s | at 3600 s | growth | receptors at 2400 s | at 3600 s | growth | coverage | hits/pred | event-acc | markov |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
world_args=(--precision laser=10 --precision sonar=1 --precision external=1 --clustering.hysteresis=0.8 --warmup 300)
for seed in 1 2 3; do
  progress "ratem-world seed $seed"
  "$world" --seed $seed --duration 2400 --csv "$work/world${seed}_2400" 2>/dev/null
  "$world" --seed $seed --duration 3600 --csv "$work/world$seed" 2>/dev/null
  "$sim" --samples "$work/world${seed}_2400/samples.csv" "${world_args[@]}" --json | rows >"$work/w${seed}_2400.rows"
  rm -rf "$work/world${seed}_2400"
  "$sim" --samples "$work/world$seed/samples.csv" --poses "$work/world$seed/poses.csv" "${world_args[@]}" --json \
    $( [ $seed = 1 ] && echo --trace "$work/world.csv" ) | rows >"$work/w$seed.rows"
  for name in laser sonar external; do
    a=$(grep "\"name\":\"$name\"" "$work/w${seed}_2400.rows"); b=$(grep "\"name\":\"$name\"" "$work/w$seed.rows")
    echo "| $seed | $name | $(get cells "$a") | $(get cells "$b") | $(growth "$(get cells "$a")" "$(get cells "$b")") | $(get receptors "$a") | $(get receptors "$b") | $(growth "$(get receptors "$a")" "$(get receptors "$b")") | $(get coverage "$b" | short) | $(get hit_rate "$b" | short) | $(get event_accuracy "$b" | short) | $(get markov_accuracy "$b" | short) |"
  done
done
echo
echo "Targets: cells and receptors grow less than 10 % over the last 1200 s; the internal sensors"
echo "(laser, sonar) predict at coverage >= 0.6 with hits/pred >= 0.5. 381332b on the same runs:"
echo "cells +17 to +34 %, receptors +35 to +50 %, coverage 0.25-0.39, hits/pred 0.39-0.44,"
echo "event-acc 0.15-0.21 (seeds 1-3, the same inputs)."
echo
echo "## 3. The physical experiment (figure 3) on ratem-world"
echo
echo "The runs of section 2, 3600 s each: on-board laser (90 beams, 5 Hz, clustering precision"
echo "10), sonar ring (16, 8 Hz, precision 1), external laser on a corridor wall (90 beams, 5 Hz,"
echo "precision 1) that sees the robot only within 4 m. Clustering hysteresis 0.8 (the winner"
echo "changes only to a cell closer than 0.8 times the winner's distance; not in the paper, see"
echo "docs/design.md 3a). Warm-up 300 events per modality."
echo "\"in range\" / \"out\" split the internal sensors' hits/pred by whether the robot was in"
echo "the external sensor's range; the same runs were made without the external modality."
echo
echo "| seed | modality | external daemon | cells | receptors | hits/pred | coverage | in range | out | event-acc | markov | loc. median m | within 1 m |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for seed in 1 2 3; do
  progress "ratem-world seed $seed without the external sensor"
  "$sim" --samples "$work/world$seed/samples.csv" --poses "$work/world$seed/poses.csv" "${world_args[@]}" \
    --drop external --json | rows >"$work/w${seed}_without.rows"
  for ext in with without; do
    file=$work/w$seed.rows; [ $ext = without ] && file=$work/w${seed}_without.rows
    while read -r line; do
      echo "| $seed | $(get name "$line") | $ext | $(get cells "$line") | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $(ratio "$(get in_range_hits "$line")" "$(get in_range_predictions "$line")") | $(ratio "$(get out_range_hits "$line")" "$(get out_range_predictions "$line")") | $(get event_accuracy "$line" | short) | $(get markov_accuracy "$line" | short) | $(get localisation_median_m "$line") | $(get localisation_within_1m "$line" | short) |"
    done <"$file"
  done
  rm -rf "$work/world$seed"
done
./scripts/plot-trace.sh "$work/world.csv" "$plots/fig3-world.png" "ratem-world, seed 1: activity and H(t) per modality (figure 3)" >/dev/null
echo
echo "Paper: near zero for the first three passes, then 50-60 % correct predictions among"
echo "several hundred receptors for both sensors; the external sensor slightly better and"
echo "boosting the internal one while the robot is in its range."
echo
echo "![figure 3 on ratem-world](plots/fig3-world.png)"
echo
echo "## 4. Recorded logs"
echo
echo "| log | modality | precision | samples | cells | events | receptors | hits/pred | coverage | event-acc | markov | exact-NN hits/pred | loc. median m | within 1 m |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
run_log() {  # run_log LABEL PRECISION ratem-sim-input-args...
  local label=$1 p=$2; shift 2
  "$sim" "$@" --warmup 200 --baselines --json | rows | while read -r line; do
    echo "| $label | $(get name "$line") | $p | $(get samples "$line") | $(get cells "$line") | $(get events "$line") | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $(get event_accuracy "$line" | short) | $(get markov_accuracy "$line" | short) | $(get exact_hit_rate "$line" | short) | $(get localisation_median_m "$line") | $(get localisation_within_1m "$line" | short) |"
  done
}
progress "recorded logs"
for p in 5 7; do
  run_log "UCI wall-following sonar (24, ~9 Hz)" $p --uci-sonar tests/data/uci-wall-following-sonar24.csv.gz --precision sonar=$p
done
for p in 15 25; do
  run_log "Radish intel (laser every ~3 s)" $p --carmen tests/data/radish-intel-corrected.log.gz --precision laser=$p
  run_log "Radish ACES" $p --carmen tests/data/radish-aces-corrected.log.gz --precision laser=$p
done
# Held out (tests/data/README.md): reported only, never tuned on; run at the
# setting of the other lasers, not at one chosen for them.
run_log "Radish Freiburg 101 (held out, 360 beams)" 25 --carmen tests/data/radish-freiburg-101-corrected.log.gz --precision laser=25
run_log "Radish Edmonton (held out)" 25 --carmen tests/data/radish-edmonton-corrected.log.gz --precision laser=25
"$sim" --uci-sonar tests/data/uci-wall-following-sonar24.csv.gz --precision sonar=7 --trace "$work/uci.csv" >/dev/null
./scripts/plot-trace.sh "$work/uci.csv" "$plots/uci-sonar.png" "UCI wall-following sonar, precision 7" >/dev/null
for log in intel aces; do
  "$sim" --carmen tests/data/radish-$log-corrected.log.gz --precision laser=25 --trace "$work/$log.csv" >/dev/null
  ./scripts/plot-trace.sh "$work/$log.csv" "$plots/radish-$log.png" "Radish $log laser, precision 25" 50 >/dev/null
done
echo
echo "The two logs marked held out are used only here, to report: nothing was tuned on them."
echo "The logs' first 200 events are not scored. Random pick among the receptors would give"
echo "1/receptors. Localisation is scored where the log has poses (the lasers' corrected poses)."
echo
echo "![UCI sonar](plots/uci-sonar.png)"
echo "![Radish intel](plots/radish-intel.png)"
echo "![Radish ACES](plots/radish-aces.png)"
} >"$out"
cat "$out" docs/results-notes.md >docs/results.md
cat docs/results.md
