#!/usr/bin/env bash
# Reproduces every figure of docs/results.md, in virtual time, and rewrites it:
# the paper's simulated experiments (5-1), the physical experiment (figure 3)
# on ratem-world with and without the external sensor, and the recorded logs
# (UCI sonar, Radish intel and ACES lasers) against a first-order Markov
# predictor and exact-nearest-neighbour clustering. Plots go to docs/plots/.
# Usage: scripts/experiments.sh   (about a minute)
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

out=$work/results.md
{
echo "# Results"
echo
echo "Every figure below was measured by \`./scripts/experiments.sh\` (virtual time, deterministic"
echo "for the seeds shown) on $(date -u +%Y-%m-%d); rerun it to reproduce the tables and plots."
echo "hits/pred is the paper's H: the share of predictions that named the exact next receptor."
echo "event-acc is the share that named the right next event, the level at which a first-order"
echo "Markov predictor (markov) on the same events can be compared."
echo
echo "## 1. Simulated experiments (paper 5-1)"
echo
echo "| experiment | seed | modality | hits/pred | receptors | paper |"
echo "|---|---|---|---|---|---|"
for scenario in random predictable bifurcation; do
  case $scenario in random) w=1000 ;; predictable) w=30 ;; bifurcation) w=500 ;; esac
  for seed in 1 2 3; do
    "$sim" --scenario $scenario --seed $seed --warmup $w --json | rows | while read -r line; do
      name=$(get name "$line")
      case $scenario/$name in
        random/*) paper="about 10 %" ;; predictable/*) paper="approaching 100 %" ;;
        bifurcation/A) paper="95 %" ;; *) paper="100 %" ;;
      esac
      echo "| $scenario (warm-up $w) | $seed | $name | $(get hit_rate "$line" | cut -c1-5) | $(get receptors "$line") | $paper |"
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
echo "![figure 1, random](plots/fig1-random.png)"
echo "![figure 1, predictable](plots/fig1-predictable.png)"
echo "![figure 2](plots/fig2-bifurcation.png)"
echo
echo "## 2. The physical experiment (figure 3) on ratem-world"
echo
echo "ratem-world, seeds 1-3, 1800 s of virtual time each (about 25 passes of the robot through"
echo "four rooms and a corridor): on-board laser (90 beams, 5 Hz, clustering precision 10),"
echo "sonar ring (16, 8 Hz, precision 1), external laser on a corridor wall (90 beams, 5 Hz,"
echo "precision 1) that sees the robot only within 4 m. Clustering hysteresis 0.8 (the winner"
echo "changes only to a cell closer than 0.8 times the winner's distance; not in the paper, see"
echo "docs/design.md 3a). Warm-up 300 events per modality."
echo "\"in range\" / \"out\" split the internal sensors' hits/pred by whether the robot was in"
echo "the external sensor's range; the same runs were made without the external modality."
echo
echo "| seed | modality | external daemon | cells | receptors | hits/pred | in range | out | event-acc | markov | loc. median m | within 1 m |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for seed in 1 2 3; do
  "$world" --seed $seed --duration 1800 --csv "$work/world$seed" 2>/dev/null
  for ext in with without; do
    drop=(); [ $ext = without ] && drop=(--drop external)
    "$sim" --samples "$work/world$seed/samples.csv" --poses "$work/world$seed/poses.csv" \
      --precision laser=10 --precision sonar=1 --precision external=1 --clustering.hysteresis=0.8 \
      --warmup 300 --json \
      "${drop[@]}" ${seed:+} $( [ $seed = 1 ] && [ $ext = with ] && echo --trace "$work/world.csv" ) |
      rows | while read -r line; do
        echo "| $seed | $(get name "$line") | $ext | $(get cells "$line") | $(get receptors "$line") | $(get hit_rate "$line" | cut -c1-5) | $(ratio "$(get in_range_hits "$line")" "$(get in_range_predictions "$line")") | $(ratio "$(get out_range_hits "$line")" "$(get out_range_predictions "$line")") | $(get event_accuracy "$line" | cut -c1-5) | $(get markov_accuracy "$line" | cut -c1-5) | $(get localisation_median_m "$line") | $(get localisation_within_1m "$line" | cut -c1-5) |"
      done
  done
done
./scripts/plot-trace.sh "$work/world.csv" "$plots/fig3-world.png" "ratem-world, seed 1: activity and H(t) per modality (figure 3)" >/dev/null
echo
echo "Paper: near zero for the first three passes, then 50-60 % correct predictions among"
echo "several hundred receptors for both sensors; the external sensor slightly better and"
echo "boosting the internal one while the robot is in its range."
echo
echo "![figure 3 on ratem-world](plots/fig3-world.png)"
echo
echo "## 3. Recorded logs"
echo
echo "| log | modality | precision | samples | cells | events | receptors | hits/pred | event-acc | markov | exact-NN hits/pred | loc. median m | within 1 m |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
run_log() {  # run_log LABEL PRECISION ratem-sim-input-args...
  local label=$1 p=$2; shift 2
  "$sim" "$@" --warmup 200 --baselines --json | rows | while read -r line; do
    echo "| $label | $(get name "$line") | $p | $(get samples "$line") | $(get cells "$line") | $(get events "$line") | $(get receptors "$line") | $(get hit_rate "$line" | cut -c1-5) | $(get event_accuracy "$line" | cut -c1-5) | $(get markov_accuracy "$line" | cut -c1-5) | $(get exact_hit_rate "$line" | cut -c1-5) | $(get localisation_median_m "$line") | $(get localisation_within_1m "$line" | cut -c1-5) |"
  done
}
for p in 5 7; do
  run_log "UCI wall-following sonar (24, ~9 Hz)" $p --uci-sonar tests/data/uci-wall-following-sonar24.csv.gz --precision sonar=$p
done
for p in 15 25; do
  run_log "Radish intel (laser every ~3 s)" $p --carmen tests/data/radish-intel-corrected.log.gz --precision laser=$p
  run_log "Radish ACES" $p --carmen tests/data/radish-aces-corrected.log.gz --precision laser=$p
done
"$sim" --uci-sonar tests/data/uci-wall-following-sonar24.csv.gz --precision sonar=7 --trace "$work/uci.csv" >/dev/null
./scripts/plot-trace.sh "$work/uci.csv" "$plots/uci-sonar.png" "UCI wall-following sonar, precision 7" >/dev/null
for log in intel aces; do
  "$sim" --carmen tests/data/radish-$log-corrected.log.gz --precision laser=25 --trace "$work/$log.csv" >/dev/null
  ./scripts/plot-trace.sh "$work/$log.csv" "$plots/radish-$log.png" "Radish $log laser, precision 25" 50 >/dev/null
done
echo
echo "The logs' first 200 events are not scored. Random pick among the receptors would give"
echo "1/receptors. Localisation is scored where the log has poses (the lasers' corrected poses)."
echo
echo "![UCI sonar](plots/uci-sonar.png)"
echo "![Radish intel](plots/radish-intel.png)"
echo "![Radish ACES](plots/radish-aces.png)"
} >"$out"
cat "$out" docs/results-notes.md >docs/results.md
cat docs/results.md
