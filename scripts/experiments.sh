#!/usr/bin/env bash
# Reproduces every figure of docs/results.md, in virtual time, and rewrites it:
# the paper's simulated experiments (5-1); the convergence of the map (random
# stream, uneven intervals, repeated events, ratem-world over an hour); the
# physical experiment (figure 3) on ratem-world with and without the external
# sensor; the recorded logs (UCI sonar, Radish intel and ACES lasers)
# against a first-order Markov predictor and exact-nearest-neighbour
# clustering; and the targets of section 5, with the internal sensors and the logs
# along the precision axis. Plots go to docs/plots/.
# Usage: scripts/experiments.sh   (about 7 minutes of CPU; 15 on a busy 2-core machine)
# A run that changes no figure leaves docs/results.md as it was, date included.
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
get() {  # get FIELD LINE: the first such key (by_source repeats "predictions" and "hits"); empty if none
  { grep -o "\"$1\":\"\{0,1\}[^,}\"]*" <<<"$2" || true; } | head -1 | sed "s/^\"$1\":\"\{0,1\}//"
}
source_of() {  # source_of SOURCE LINE: "hits/predictions" of one prediction source
  grep -o "\"$1\":{\"predictions\":[0-9]*,\"hits\":[0-9]*}" <<<"$2" | head -1 |
    sed 's/.*"predictions":\([0-9]*\),"hits":\([0-9]*\)}/\2\/\1/'
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.3f", a / b; else printf "-" }'; }
growth() { awk -v a="$1" -v b="$2" 'BEGIN { if (a > 0) printf "%+.1f %%", 100 * (b / a - 1); else printf "-" }'; }
fixed() {  # fixed DIGITS: a number of ratem-sim's JSON (full precision) with DIGITS after the point
  awk -v d="$1" '{ if ($0 ~ /^-?[0-9]/) printf "%." d "f\n", $0; else print }'
}
# short [DIGITS]: the first 5 characters of the number with DIGITS (6) after
# the point, as the tables have shown them since ratem-sim printed 6 (4 for
# the localisation figures) itself.
short() { fixed "${1:-6}" | cut -c1-5; }
yes_if() { awk "BEGIN { if ($1) print \"yes\"; else print \"no\" }"; }  # yes_if "0.3 >= 0.2"
progress() { echo "experiments: $*" >&2; }
# plot_head OUTPUT TITLE XLABEL YLABEL: the first lines of a gnuplot script for an 800x560 plot.
plot_head() {
  echo "set terminal pngcairo size 800,560 noenhanced"
  echo "set output '$1'"
  echo "set title '$2'"
  echo "set xlabel '$3'"
  echo "set ylabel '$4'"
}
# plot_series FILE X Y: for each series of FILE (its first column, sorted), the inline data of
# columns X and Y, ended by "e".
plot_series() {
  for series in $(cut -d' ' -f1 "$1" | sort -u); do
    awk -v s="$series" -v x="$2" -v y="$3" '$1 == s { print $x, $y }' "$1"
    echo e
  done
}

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

# Section 6: cells that are places. Reads the rows of sections 2-4
# and runs the held-out seed, the main job's growth in virtual time and the
# precision/recall sweeps.
places_section() {
echo
echo "## 6. Places: cells that are places, a map that stops growing (issue 26)"
echo
echo "The laser's cells on scan_match (\\"now\\") against signed_pairs (\\"before\\": 22baccb's"
echo "default, measured again here on the same inputs). The oracle is the world itself: the"
echo "distinct places the robot's true poses visited, by leader clustering at 1 m and 45 degrees"
echo "(metrics::LeaderPlaces, from the poses only; a change is a pose whose leader differs from"
echo "the one before's). Growth is over the last 1200 s (the same seed's 2400 s run). Place"
echo "precision: of the laser's samples in the second half whose cell had members 30 s or more"
echo "earlier, the share within 1 m (median) of them; recall: of the revisits (within 1 m and 45"
echo "degrees of a pose 30 s or more earlier), the share whose cell had such a member within 1 m"
echo "(metrics::ScorePlaces). Recognitions: section 3's localisation precision and recall."
echo "Seeds 1-3 are the tuning seeds; seed 4 was never looked at while tuning (held out)."
echo
echo "| seed | front end | oracle places | growth | cells | growth | cells / oracle | receptors | growth | receptors / oracle | events / min | oracle changes / min | events / changes |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
progress "places: held-out seed 4"
"$world" --seed 4 --duration 2400 --csv "$work/world4_2400" 2>/dev/null
"$world" --seed 4 --duration 3600 --csv "$work/world4" 2>/dev/null
for run in "" _before; do
  extra=(); [ "$run" = _before ] && extra=("${before_args[@]}")
  "$sim" $(world_in "$work/world4_2400") "${world_args[@]}" "${extra[@]}" --json 2>/dev/null |
    rows >"$work/w4_2400$run.rows"
  trace=(); [ "$run" = "" ] && trace=(--trace "$work/world4.csv")
  "$sim" $(world_in "$work/world4") "${world_args[@]}" "${extra[@]}" "${trace[@]}" --json 2>/dev/null |
    rows >"$work/w4$run.rows"
done
rm -rf "$work/world4_2400" "$work/world4"
: >"$work/places.targets"
for seed in 1 2 3 4; do
  for run in _before ""; do
    a=$(grep '"name":"laser"' "$work/w${seed}_2400$run.rows"); b=$(grep '"name":"laser"' "$work/w$seed$run.rows")
    front=scan_match; [ "$run" = _before ] && front=signed_pairs
    label=$seed; [ $seed = 4 ] && label="4 (held out)"
    minutes=$(awk -v d="$(get duration_s "$b")" 'BEGIN { print d / 60 }')
    per_min() { awk -v n="$1" -v m="$minutes" 'BEGIN { printf "%.1f", n / m }'; }
    echo "| $label | $front | $(get oracle_places "$b") | $(growth "$(get oracle_places "$a")" "$(get oracle_places "$b")") | $(get cells "$b") | $(growth "$(get cells "$a")" "$(get cells "$b")") | $(ratio "$(get cells "$b")" "$(get oracle_places "$b")") | $(get receptors "$b") | $(growth "$(get receptors "$a")" "$(get receptors "$b")") | $(ratio "$(get receptors "$b")" "$(get oracle_places "$b")") | $(per_min "$(get events "$b")") | $(per_min "$(get oracle_changes "$b")") | $(ratio "$(get events "$b")" "$(get oracle_changes "$b")") |"
  done
done
echo
echo "| seed | front end | place precision | place recall | revisits | loc. precision | loc. recall | hits/pred | coverage | event-acc | markov | in range: laser / sonar / external hits/pred |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for seed in 1 2 3 4; do
  for run in _before ""; do
    b=$(grep '"name":"laser"' "$work/w$seed$run.rows")
    front=scan_match; [ "$run" = _before ] && front=signed_pairs
    label=$seed; [ $seed = 4 ] && label="4 (held out)"
    in_range=""
    for m in laser sonar external; do
      l=$(grep "\"name\":\"$m\"" "$work/w$seed$run.rows")
      in_range="$in_range / $(ratio "$(get in_range_hits "$l")" "$(get in_range_predictions "$l")")"
    done
    echo "| $label | $front | $(get place_precision "$b" | short) | $(get place_recall "$b" | short) | $(get place_revisits "$b") | $(get localisation_precision "$b" | short 4) | $(get localisation_recall "$b" | short 4) | $(get hit_rate "$b" | short) | $(get coverage "$b" | short) | $(get event_accuracy "$b" | short) | $(get markov_accuracy "$b" | short) | ${in_range# / } |"
  done
done
echo
echo "### Targets"
echo
echo "Every target of issue 26 at the defaults, \"before\" being signed_pairs on the same run."
echo "hits/pred: of all predictions, and of the most confident ones at coverage 0.6, as a robot"
echo "keeping only the predictions above a confidence would (\`scripts/bounds.py confidence\`)."
echo
echo "| target | run | now | before | met |"
echo "|---|---|---|---|---|"
for seed in 1 2 3 4; do
  label="ratem-world seed $seed"; [ $seed = 4 ] && label="ratem-world seed 4 (held out)"
  a=$(grep '"name":"laser"' "$work/w${seed}_2400.rows"); b=$(grep '"name":"laser"' "$work/w$seed.rows")
  a0=$(grep '"name":"laser"' "$work/w${seed}_2400_before.rows"); b0=$(grep '"name":"laser"' "$work/w${seed}_before.rows")
  o=$(get oracle_places "$b"); o2=$(get oracle_places "$a")
  og=$(awk -v a="$o2" -v b="$o" 'BEGIN { printf "%.1f", 100 * (b / a - 1) }')
  pct() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", 100 * (b / a - 1) }'; }
  c=$(get cells "$b"); r=$(get receptors "$b"); c0=$(get cells "$b0"); r0=$(get receptors "$b0")
  echo "| cells <= 1.5 x oracle places, receptors <= 2 x | $label | $c and $r for $o ($(ratio "$c" "$o")x, $(ratio "$r" "$o")x) | $c0 and $r0 ($(ratio "$c0" "$o")x, $(ratio "$r0" "$o")x) | $(yes_if "$c <= 1.5 * $o && $r <= 2 * $o") |"
  cg=$(pct "$(get cells "$a")" "$c"); rg=$(pct "$(get receptors "$a")" "$r")
  cg0=$(pct "$(get cells "$a0")" "$c0"); rg0=$(pct "$(get receptors "$a0")" "$r0")
  echo "| growth over the last 1200 s <= oracle's + 5 points | $label | cells $cg %, receptors $rg %, oracle $og % | cells $cg0 %, receptors $rg0 % | $(yes_if "$cg <= $og + 5 && $rg <= $og + 5") |"
  e=$(get events "$b"); e0=$(get events "$b0"); ch=$(get oracle_changes "$b")
  echo "| events <= 2 x oracle place changes | $label | $e for $ch ($(ratio "$e" "$ch")x) | $e0 ($(ratio "$e0" "$ch")x) | $(yes_if "$e <= 2 * $ch") |"
  pp=$(get place_precision "$b" | short); pr=$(get place_recall "$b" | short)
  pp0=$(get place_precision "$b0" | short); pr0=$(get place_recall "$b0" | short)
  echo "| place precision >= 0.85 at recall >= 0.7 | $label | $pp at $pr | $pp0 at $pr0 | $(yes_if "$pp >= 0.85 && $pr >= 0.7") |"
  lp=$(get localisation_precision "$b" | short 4); lr=$(get localisation_recall "$b" | short 4)
  lp0=$(get localisation_precision "$b0" | short 4); lr0=$(get localisation_recall "$b0" | short 4)
  echo "| recognitions >= 0.95 precise at recall >= 0.6 | $label | $lp at $lr | $lp0 at $lr0 | $(yes_if "$lp >= 0.95 && $lr >= 0.6") |"
  hp=$(get hit_rate "$b" | short); cv=$(get coverage "$b" | short)
  hp0=$(get hit_rate "$b0" | short); cv0=$(get coverage "$b0" | short)
  ./scripts/bounds.py confidence "$work/world$seed.csv" --warmup 300 >"$work/conf$seed"
  kept=$(awk '/^laser:/ { on = 1 } /^[a-z]+:/ && !/^laser:/ { on = 0 }
    on && /the most confident at coverage 0.6:/ && $NF != "-" { print $(NF - 3) }' "$work/conf$seed")
  m1=$(awk '/^laser:/ { on = 1 } /^[a-z]+:/ && !/^laser:/ { on = 0 }
    on && /markov-1 keeping its most confident at coverage 0.6:/ && $NF != "-" { print $(NF - 3) }' "$work/conf$seed")
  met="no"
  [ "$(yes_if "$hp >= 0.6 && $cv >= 0.6")" = yes ] && met="yes"
  [ $met = no ] && [ -n "$kept" ] && [ "$(yes_if "$kept >= 0.6")" = yes ] && met="yes, keeping the most confident"
  echo "| hits/pred >= 0.6 at coverage >= 0.6 | $label | all $hp at $cv; the most confident at 0.6: ${kept:--} (markov-1 of the same events: ${m1:--}) | $hp0 at $cv0 | $met |"
  l=$(grep '"name":"laser"' "$work/w$seed.rows"); so=$(grep '"name":"sonar"' "$work/w$seed.rows"); ex=$(grep '"name":"external"' "$work/w$seed.rows")
  xl=$(ratio "$(get in_range_hits "$l")" "$(get in_range_predictions "$l")"); xs=$(ratio "$(get in_range_hits "$so")" "$(get in_range_predictions "$so")")
  xe=$(get hit_rate "$ex" | short)
  met=$(awk -v e="$xe" -v l="$xl" -v s="$xs" 'BEGIN {
    print (e != "-" && l != "-" && s != "-" && e + 0 >= l + 0 && e + 0 >= s + 0) ? "yes" : "no" }')
  echo "| external's hits/pred >= the internal ones' in its range | $label | external $xe, laser $xl, sonar $xs in range | - | $met |"
done
# The main job (scripts/run.sh: seed 1, 720 s, the daemons' settings, warm-up
# 100), in virtual time: receptors after 240, 480 and 720 s.
progress "places: the main job's receptor curve"
"$world" --seed 1 --duration 720 --csv "$work/main" 2>/dev/null
for d in 240 480 720; do
  awk -F, -v d=$d 'NR == 1 || $1 <= d' "$work/main/samples.csv" >"$work/main/s$d.csv"
  awk -F, -v d=$d 'NR == 1 || $1 <= d' "$work/main/poses.csv" >"$work/main/p$d.csv"
  "$sim" --samples "$work/main/s$d.csv" --poses "$work/main/p$d.csv" --geometry "$work/main/geometry.csv" \
    --clustering.hysteresis=0.8 --warmup 100 --json 2>/dev/null | rows | grep '"name":"laser"' >"$work/main$d.row"
done
r240=$(get receptors "$(cat "$work/main240.row")"); r480=$(get receptors "$(cat "$work/main480.row")"); r720=$(get receptors "$(cat "$work/main720.row")")
last=$((r720 - r480))
echo "| the laser's receptor curve bends: its last 240 s add less than a third of its first 240 s | main job (seed 1, 720 s, virtual time) | +$r240 then +$last ($(ratio "$last" "$r240") of the first) | - | $(yes_if "$last * 3 < $r240") |"
rm -rf "$work/main"
for log in intel aces; do
  line=$(grep '"name":"laser"' <("$sim" --carmen tests/data/radish-$log-corrected.log.gz --warmup 100 --json 2>/dev/null | rows))
  line0=$(grep '"name":"laser"' <("$sim" --carmen tests/data/radish-$log-corrected.log.gz --warmup 100 --features laser=signed_pairs --json 2>/dev/null | rows))
  pp=$(get place_precision "$line" | short); pr=$(get place_recall "$line" | short)
  pp0=$(get place_precision "$line0" | short); pr0=$(get place_recall "$line0" | short)
  if [ $log = intel ]; then want="0.9 at recall >= 0.5"; test="$pp >= 0.9 && $pr >= 0.5"; else want="0.85 at recall >= 0.25"; test="$pp >= 0.85 && $pr >= 0.25"; fi
  echo "| place precision >= $want | Radish $log | $pp at $pr ($(get place_revisits "$line") revisits) | $pp0 at $pr0 | $(yes_if "$test") |"
done
for log in freiburg-101 edmonton; do
  line=$(grep '"name":"laser"' <("$sim" --carmen tests/data/radish-$log-corrected.log.gz --warmup 100 --json 2>/dev/null | rows))
  line0=$(grep '"name":"laser"' <("$sim" --carmen tests/data/radish-$log-corrected.log.gz --warmup 100 --features laser=signed_pairs --json 2>/dev/null | rows))
  echo "| report (held out, never tuned on) | Radish $log | place precision $(get place_precision "$line" | short) at recall $(get place_recall "$line" | short) ($(get place_revisits "$line") revisits), $(get cells "$line") cells | $(get place_precision "$line0" | short) at $(get place_recall "$line0" | short), $(get cells "$line0") cells | - |"
done
echo
echo "The world's rooms alias by design (A and B nearly mirror each other; every room's corners"
echo "look alike from close by), so one scan cannot always tell them apart; a held-out row"
echo "is reported, never tuned on."
echo
echo "### Place precision against recall: scan_match and signed_pairs"
echo
echo "The laser alone. scan_match along clustering.match_auto_factor (the inlier floor, 0.6 to"
echo "0.9; 0.8 is the default), signed_pairs along clustering.auto_factor (its precision, 0.25 to"
echo "2; 1 is the default), on ratem-world seed 1 (3600 s) and the tuning logs."
echo
echo "| run | front end | setting | cells | place precision | place recall |"
echo "|---|---|---|---|---|---|"
progress "places: precision / recall sweeps"
"$world" --seed 1 --duration 3600 --csv "$work/world1" 2>/dev/null
: >"$work/places-pr.dat"
for input in world intel aces; do
  case $input in
    world) args=($(world_in "$work/world1") "${world_args[@]}" --drop sonar --drop external) ;;
    *) args=(--carmen tests/data/radish-$input-corrected.log.gz --warmup 100) ;;
  esac
  for f in 0.6 0.7 0.8 0.9; do
    line=$("$sim" "${args[@]}" --clustering.match_auto_factor=$f --json 2>/dev/null | rows | grep '"name":"laser"')
    echo "| $input | scan_match | match_auto_factor $f | $(get cells "$line") | $(get place_precision "$line" | short) | $(get place_recall "$line" | short) |"
    echo "$input-scan_match $(get place_recall "$line") $(get place_precision "$line")" >>"$work/places-pr.dat"
  done
  for f in 0.25 0.5 1 2; do
    line=$("$sim" "${args[@]}" --features laser=signed_pairs --clustering.auto_factor=$f --json 2>/dev/null | rows | grep '"name":"laser"')
    echo "| $input | signed_pairs | auto_factor $f | $(get cells "$line") | $(get place_precision "$line" | short) | $(get place_recall "$line" | short) |"
    echo "$input-signed_pairs $(get place_recall "$line") $(get place_precision "$line")" >>"$work/places-pr.dat"
  done
done
rm -rf "$work/world1"
{
  plot_head "$plots/places-pr.png" 'Cells as places: precision against recall (the laser alone)' \
    'place recall (revisits whose cell had an earlier member within 1 m)' \
    'place precision (samples within 1 m, median, of their cell)'
  echo "set xrange [0:1]; set yrange [0:1.05]; set key bottom left; set grid"
  printf "plot"
  sep=""
  for series in $(cut -d' ' -f1 "$work/places-pr.dat" | sort -u); do
    style=1; case $series in *signed_pairs) style=2 ;; esac
    colour=1; case $series in intel*) colour=2 ;; aces*) colour=3 ;; esac
    printf "%s '-' using 1:2 with linespoints dt %d lc %d lw 2 title '%s'" "$sep" "$style" "$colour" "$series"
    sep=","
  done
  echo
  plot_series "$work/places-pr.dat" 2 3
} | gnuplot
echo
echo "![place precision against recall](plots/places-pr.png)"
}

out=$work/results.md
{
echo "# Results"
echo
echo "Every figure below was measured by \`./scripts/experiments.sh\` (virtual time, deterministic"
echo "for the seeds shown) on $(date -u +%Y-%m-%d); rerun it to reproduce the tables and plots."
echo "hits/pred is the paper's H: the share of predictions that named the exact next receptor."
echo "coverage is the share of scored events at which a prediction stood; event-acc the share of"
echo "scored events whose forecast named the right next event (so a node that seldom predicts"
echo "cannot look good), the level at which a first-order Markov predictor (markov, over the same"
echo "scored events) can be compared. The forecast (mapping.forecast_practice, docs/design.md 3e)"
echo "is the predicted receptor's event once the winner is practised, else the event that the"
echo "receptors of the winner's event support most; \"E15 event-acc\" is the same share for the"
echo "predicted receptor's event alone, which event-acc was until 2026-12-20. markov-4 is a Markov predictor of the last four events"
echo "(backing off to fewer where a context is new): how much a predictor that reads the sequence"
echo "gains from context on these events. recurring is the share of scored events whose event had come before, a bound"
echo "on every event-level accuracy (no predictor names an event it has not seen)."
echo "The columns \"381332b\" were measured once with the build of"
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
echo "rooms and a corridor), the default settings of section 3 below. Growth is over the last 1200 s (the"
echo "same seed's run of 2400 s is the same world up to then)."
echo
echo "| seed | modality | cells at 2400 s | at 3600 s | growth | receptors at 2400 s | at 3600 s | growth | coverage | hits/pred | event-acc | markov | markov-4 | recurring |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
# Default settings (ratem-sim's): the laser takes scan_match (places,
# docs/design.md "Places"), the external laser foreground, the sonar raw
# samples at the precision "auto" chooses.
# The external sensor on foreground makes about 260 events an hour (only
# while it sees the robot): it is scored after 50.
world_args=(--clustering.hysteresis=0.8 --warmup 300 --warmup-of external=50)
# The build before places: the laser on signed_pairs and the external
# laser on raw samples, both at "auto".
before_args=(--features laser=signed_pairs --features external=raw --precision external=auto)
world_in() {  # world_in DIR: ratem-sim's input arguments for a ratem-world --csv DIR
  echo --samples "$1/samples.csv" --poses "$1/poses.csv" --geometry "$1/geometry.csv"
}
# The internal sensors alone at "auto" and at coarser precisions (section 5).
declare -A sweep=([laser]="auto 0.09 0.1 0.11 0.12 0.15" [sonar]="auto 2.5 3.5 5")
for seed in 1 2 3; do
  progress "ratem-world seed $seed"
  "$world" --seed $seed --duration 2400 --csv "$work/world${seed}_2400" 2>/dev/null
  "$world" --seed $seed --duration 3600 --csv "$work/world$seed" 2>/dev/null
  "$sim" $(world_in "$work/world${seed}_2400") "${world_args[@]}" --json 2>/dev/null | rows >"$work/w${seed}_2400.rows"
  "$sim" $(world_in "$work/world${seed}_2400") "${world_args[@]}" "${before_args[@]}" --json 2>/dev/null |
    rows >"$work/w${seed}_2400_before.rows"
  rm -rf "$work/world${seed}_2400"
  "$sim" $(world_in "$work/world$seed") "${world_args[@]}" --json --trace "$work/world$seed.csv" \
    2>/dev/null | rows >"$work/w$seed.rows"
  [ $seed = 1 ] && cp "$work/world1.csv" "$work/world.csv"
  "$sim" $(world_in "$work/world$seed") "${world_args[@]}" "${before_args[@]}" --json 2>/dev/null |
    rows >"$work/w${seed}_before.rows"
  for name in laser sonar external; do
    a=$(grep "\"name\":\"$name\"" "$work/w${seed}_2400.rows"); b=$(grep "\"name\":\"$name\"" "$work/w$seed.rows")
    echo "| $seed | $name | $(get cells "$a") | $(get cells "$b") | $(growth "$(get cells "$a")" "$(get cells "$b")") | $(get receptors "$a") | $(get receptors "$b") | $(growth "$(get receptors "$a")" "$(get receptors "$b")") | $(get coverage "$b" | short) | $(get hit_rate "$b" | short) | $(get event_accuracy "$b" | short) | $(get markov_accuracy "$b" | short) | $(get markov4_accuracy "$b" | short) | $(get recurring_share "$b" | short) |"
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
echo "The runs of section 2, 3600 s each, at ratem-sim's default settings: the on-board laser"
echo "(90 beams, 5 Hz) takes scan_match, its cells places of 1 m (column p: the place radius;"
echo "section 6); the external laser on a corridor wall (90 beams, 5 Hz, sees the robot only"
echo "within 4 m) takes foreground, cells of 0.5 m of where the robot is in its view; the sonar"
echo "ring (16, 8 Hz) raw samples at the precision \"auto\" chooses from its first 300 (column p)."
echo "Clustering hysteresis 0.8 (the winner changes only to a cell closer than 0.8 times the"
echo "winner's distance; not in the paper, see docs/design.md 3a). Warm-up 300 events per modality, 50 for"
echo "the external sensor (on foreground it makes about 260 events an hour)."
echo "\"in range\" / \"out\" split the internal sensors' hits/pred by whether the robot was in"
echo "the external sensor's range; the same runs were made without the external modality."
echo "loc. precision / recall: of the recognised events, those whose receptor's earlier"
echo "activations lie within 1 m (median); of the revisits (within 1 m of a position of 30 s or"
echo "more before), those recognised. known revisits: of the revisits, those whose event had come within"
echo "1 m of them before (30 s or more earlier): a bound on the revisits any map of these events can"
echo "recognise right (a place whose event is new there has no receptor that names it)."
echo
echo "| seed | modality | external daemon | p | cells | receptors | hits/pred | coverage | in range | out | event-acc | markov | loc. median m | loc. precision | loc. recall | known revisits | E15 event-acc |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for seed in 1 2 3; do
  progress "ratem-world seed $seed without the external sensor"
  "$sim" $(world_in "$work/world$seed") "${world_args[@]}" \
    --drop external --json 2>/dev/null | rows >"$work/w${seed}_without.rows"
  for ext in with without; do
    file=$work/w$seed.rows; [ $ext = without ] && file=$work/w${seed}_without.rows
    while read -r line; do
      echo "| $seed | $(get name "$line") | $ext | $(get precision "$line" | short) | $(get cells "$line") | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $(ratio "$(get in_range_hits "$line")" "$(get in_range_predictions "$line")") | $(ratio "$(get out_range_hits "$line")" "$(get out_range_predictions "$line")") | $(get event_accuracy "$line" | short) | $(get markov_accuracy "$line" | short) | $(get localisation_median_m "$line" | fixed 4) | $(get localisation_precision "$line" | short 4) | $(get localisation_recall "$line" | short 4) | $(get localisation_known "$line" | short 4) | $(get prediction_event_accuracy "$line" | short) |"
    done <"$file"
  done
  # The laser alone on each front end (docs/design.md 3h, "Places"); on
  # signed_pairs, the run at "auto" of the sweep below.
  "$sim" $(world_in "$work/world$seed") "${world_args[@]}" \
    --drop sonar --drop external --features laser=pairs --json 2>/dev/null | rows >"$work/w${seed}_pairs.rows"
  "$sim" $(world_in "$work/world$seed") "${world_args[@]}" \
    --drop sonar --drop external --json 2>/dev/null | rows >"$work/w${seed}_scan_match.rows"
  # Each internal sensor alone along the precision axis (the receptors target
  # of section 5; the laser on signed_pairs, where a precision means something).
  for name in laser sonar; do
    others=(--drop external --drop sonar --features laser=signed_pairs)
    [ $name = sonar ] && others=(--drop external --drop laser)
    for p in ${sweep[$name]}; do
      "$sim" $(world_in "$work/world$seed") "${world_args[@]}" \
        "${others[@]}" --precision $name=$p --json --trace "$work/sweep$seed-$name-$p.csv" 2>/dev/null |
        rows >"$work/sweep$seed-$name-$p.rows"
    done
  done
  cp "$work/sweep$seed-laser-auto.rows" "$work/w${seed}_signed_pairs.rows"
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
echo "### Predictions by source"
echo
echo "The same runs (with the external daemon): each modality's scored predictions split by"
echo "where they came from (prediction_source of a result, by_source of the status;"
echo "docs/design.md 3f), as hits / predictions (hits/pred). winner: an output edge of the"
echo "winner (E15); front: of another receptor of the wave front; sibling: the winner names"
echo "nothing, another receptor of its event does; carried: nothing names a successor, the"
echo "earlier prediction is still in time."
echo
echo "| seed | modality | winner | front | sibling | carried | all |"
echo "|---|---|---|---|---|---|---|"
by_source_cell() {  # by_source_cell SOURCE LINE: "hits / predictions (hits/pred)"
  local hp; hp=$(source_of "$1" "$2")
  echo "${hp%/*} / ${hp#*/} ($(ratio "${hp%/*}" "${hp#*/}"))"
}
for seed in 1 2 3; do
  while read -r line; do
    echo "| $seed | $(get name "$line") | $(by_source_cell winner "$line") | $(by_source_cell front "$line") | $(by_source_cell sibling "$line") | $(by_source_cell carried "$line") | $(get hits "$line") / $(get predictions "$line") ($(get hit_rate "$line" | short)) |"
  done <"$work/w$seed.rows"
done
echo
echo "### The laser's front end: scan_match against signed_pairs and pairs"
echo
echo "The laser alone (--drop sonar --drop external), the same runs' samples and settings, on"
echo "the default front end (scan_match), on signed_pairs (the default before it) and on pairs"
echo "(the default before docs/design.md 3h: it cannot tell a place from its mirror image, and"
echo "ratem-world's rooms A and B nearly are)."
echo
echo "| seed | front end | p | cells | receptors | hits/pred | coverage | event-acc | markov | loc. precision | loc. recall |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for seed in 1 2 3; do
  for f in scan_match signed_pairs pairs; do
    line=$(cat "$work/w${seed}_$f.rows")
    echo "| $seed | $f | $(get precision "$line" | short) | $(get cells "$line") | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $(get event_accuracy "$line" | short) | $(get markov_accuracy "$line" | short) | $(get localisation_precision "$line" | short 4) | $(get localisation_recall "$line" | short 4) |"
  done
done
echo
echo "## 4. Recorded logs"
echo
echo "At ratem-sim's default settings (\"default\": the laser's scan_match front end, column p"
echo "its place radius; the sonar's raw samples at the precision \"auto\" chooses), on the"
echo "laser's earlier front ends (signed_pairs, pairs, histogram at \"auto\") and, for"
echo "comparison, raw samples at the fixed precisions the earlier tables used (\"raw p\"). The"
echo "first 100 events of each log are not scored."
echo
echo "| log | modality | setting | p | samples | cells | events | receptors | hits/pred | coverage | event-acc | markov | markov-4 | recurring | exact-NN hits/pred | loc. median m | loc. precision | loc. recall | known revisits | E15 event-acc |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
run_log() {  # run_log LABEL SETTING ratem-sim-input-args...
  local label=$1 setting=$2; shift 2
  "$sim" "$@" --warmup 100 --baselines --json 2>/dev/null | rows | while read -r line; do
    echo "| $label | $(get name "$line") | $setting | $(get precision "$line" | short) | $(get samples "$line") | $(get cells "$line") | $(get events "$line") | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | $(get event_accuracy "$line" | short) | $(get markov_accuracy "$line" | short) | $(get markov4_accuracy "$line" | short) | $(get recurring_share "$line" | short) | $(get exact_hit_rate "$line" | short) | $(get localisation_median_m "$line" | fixed 4) | $(get localisation_precision "$line" | short 4) | $(get localisation_recall "$line" | short 4) | $(get localisation_known "$line" | short 4) | $(get prediction_event_accuracy "$line" | short) |"
  done
}
progress "recorded logs"
uci=(--uci-sonar tests/data/uci-wall-following-sonar24.csv.gz)
intel=(--carmen tests/data/radish-intel-corrected.log.gz)
aces=(--carmen tests/data/radish-aces-corrected.log.gz)
run_log "UCI wall-following sonar (24, ~9 Hz)" default "${uci[@]}" | tee "$work/uci.row"
run_log "UCI wall-following sonar (24, ~9 Hz)" "raw p 7" "${uci[@]}" --raw-front-ends --precision sonar=7
run_log "Radish intel (laser every ~3 s)" default "${intel[@]}" | tee "$work/intel.row"
run_log "Radish intel (laser every ~3 s)" signed_pairs "${intel[@]}" --features laser=signed_pairs
run_log "Radish intel (laser every ~3 s)" pairs "${intel[@]}" --features laser=pairs
run_log "Radish intel (laser every ~3 s)" histogram "${intel[@]}" --features laser=histogram
run_log "Radish intel (laser every ~3 s)" "raw p 25" "${intel[@]}" --raw-front-ends --precision laser=25
run_log "Radish ACES" default "${aces[@]}" | tee "$work/aces.row"
run_log "Radish ACES" signed_pairs "${aces[@]}" --features laser=signed_pairs
run_log "Radish ACES" pairs "${aces[@]}" --features laser=pairs
run_log "Radish ACES" histogram "${aces[@]}" --features laser=histogram
run_log "Radish ACES" "raw p 25" "${aces[@]}" --raw-front-ends --precision laser=25
# Held out (tests/data/README.md): reported only, never tuned on, at the
# default settings.
run_log "Radish Freiburg 101 (held out, 360 beams)" default --carmen tests/data/radish-freiburg-101-corrected.log.gz | tee "$work/freiburg.row"
run_log "Radish Freiburg 101 (held out, 360 beams)" signed_pairs --carmen tests/data/radish-freiburg-101-corrected.log.gz --features laser=signed_pairs
run_log "Radish Edmonton (held out)" default --carmen tests/data/radish-edmonton-corrected.log.gz | tee "$work/edmonton.row"
run_log "Radish Edmonton (held out)" signed_pairs --carmen tests/data/radish-edmonton-corrected.log.gz --features laser=signed_pairs
"$sim" "${uci[@]}" --trace "$work/uci.csv" >/dev/null 2>&1
./scripts/plot-trace.sh "$work/uci.csv" "$plots/uci-sonar.png" "UCI wall-following sonar, default settings" >/dev/null
for log in intel aces; do
  "$sim" --carmen tests/data/radish-$log-corrected.log.gz --trace "$work/$log.csv" >/dev/null 2>&1
  ./scripts/plot-trace.sh "$work/$log.csv" "$plots/radish-$log.png" "Radish $log laser, default settings" 50 >/dev/null
done
echo
echo "The two logs marked held out are used only here, to report: nothing was tuned on them."
echo "Random pick among the receptors would give 1/receptors. Localisation is scored where the"
echo "log has poses (the lasers' corrected poses)."
echo
echo "![UCI sonar](plots/uci-sonar.png)"
echo "![Radish intel](plots/radish-intel.png)"
echo "![Radish ACES](plots/radish-aces.png)"
echo
echo "## 5. Targets of issue 8 at the default settings"
echo
echo "From the tables above. \"before\" is docs/results.md of 7d9a3c8, the build before the front"
echo "ends: raw samples at the precision chosen by hand per log and modality (the best row),"
echo "warm-up 200 events on the logs; the same inputs."
echo
echo "| target | log / run | now | before | paper | met |"
echo "|---|---|---|---|---|---|"
target_rows() {  # target_rows LABEL ROWFILE BEFORE_ACC BEFORE_MARKOV
  local line acc markov
  line=$(head -1 "$2" | sed 's/^| //')
  acc=$(cut -d'|' -f11 <<<"$line" | tr -d ' '); markov=$(cut -d'|' -f12 <<<"$line" | tr -d ' ')
  echo "| event-acc >= 1.5 x markov | $1 | $acc vs $markov ($(ratio "$acc" "$markov")x) | $3 vs $4 | - | $(yes_if "$acc >= 1.5 * $markov && $markov > 0") |"
  echo "| markov >= 0.2 | $1 | $markov | $4 | - | $(yes_if "$markov >= 0.2") |"
  m4=$(cut -d'|' -f13 <<<"$line" | tr -d ' ')
  echo "| (what context holds: markov-4 / markov) | $1 | $m4 vs $markov ($(ratio "$m4" "$markov")x) | - | - | - |"
}
target_rows "UCI sonar" "$work/uci.row" 0.496 0.246
target_rows "Radish intel" "$work/intel.row" 0.022 0.031
target_rows "Radish ACES" "$work/aces.row" 0.005 0.005
target_rows "Radish Freiburg 101 (held out)" "$work/freiburg.row" 0.000 0.000
target_rows "Radish Edmonton (held out)" "$work/edmonton.row" 0.000 0.000
declare -A before=([1laser]="0.297 at 0.769" [2laser]="0.273 at 0.782" [3laser]="0.305 at 0.790"
  [1sonar]="0.341 at 0.631" [2sonar]="0.316 at 0.646" [3sonar]="0.327 at 0.647")
for seed in 1 2 3; do
  for name in laser sonar; do
    line=$(grep "\"name\":\"$name\"" "$work/w$seed.rows")
    hp=$(get hit_rate "$line" | short); cov=$(get coverage "$line" | short)
    receptors=$(get receptors "$line")
    met=$(yes_if "$hp >= 0.55 && $cov >= 0.6 && $receptors < 1000")
    if [ "$met" = no ] && [ "$(yes_if "$hp >= 0.55 && $cov >= 0.6")" = yes ]; then
      met="no (hits/pred and coverage met; receptors not in the hundreds)"
    fi
    echo "| internal hits/pred >= 0.55 at coverage >= 0.6, receptors in the hundreds | ratem-world seed $seed $name | $hp at $cov, $receptors receptors | ${before[$seed$name]} | 50-60 % among hundreds of receptors | $met |"
    prec=$(get localisation_precision "$line" | short 4); rec=$(get localisation_recall "$line" | short 4)
    echo "| localisation precision >= 0.9 at recall >= 0.5 | ratem-world seed $seed $name | $prec at $rec | - | - | $(yes_if "$prec >= 0.9 && $rec >= 0.5") |"
  done
done
echo
echo "### Receptors in the hundreds: the internal sensors along the precision axis"
echo
echo "Each internal sensor alone (section 3's front ends and settings, no other modality) at the"
echo "precision \"auto\" chooses and at coarser ones set by hand (\`--precision NAME=P\`): cells,"
echo "receptors, hits/pred; what a robot keeping the most confident predictions gets at coverage"
echo "0.6 (\`scripts/bounds.py confidence\` on the run's \`--trace\`); and what a first- and a"
echo "fourth-order Markov predictor of the same events gets when it keeps its own most confident"
echo "guesses at 0.6 (\"-\": its guesses do not reach coverage 0.6). That is a bound on these"
echo "events, since it has only to name the event where hits/pred names the receptor."
echo "Localisation as in section 3. Target: hits/pred >= 0.55 at coverage >= 0.6 with fewer"
echo "than 1000 receptors, for both sensors (here the kept predictions count; the target rows"
echo "above count all of them)."
echo
echo "| seed | modality | p | cells | receptors | hits/pred | coverage | most confident at 0.6 | markov-1 at 0.6 | markov-4 at 0.6 | loc. precision | loc. recall |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
: >"$work/sweep.dat"
for name in laser sonar; do
  for seed in 1 2 3; do
    for p in ${sweep[$name]}; do
      line=$(cat "$work/sweep$seed-$name-$p.rows")
      ./scripts/bounds.py confidence "$work/sweep$seed-$name-$p.csv" >"$work/sweep.conf"
      kept=$(awk '/the most confident at coverage 0.6:/ && $NF != "-" { print $(NF - 3) }' "$work/sweep.conf")
      m1=$(awk '/markov-1 keeping its most confident at coverage 0.6:/ && $NF != "-" { print $(NF - 3) }' "$work/sweep.conf")
      m4=$(awk '/markov-4 keeping its most confident at coverage 0.6:/ && $NF != "-" { print $(NF - 3) }' "$work/sweep.conf")
      shown=$p; [ $p = auto ] && shown="auto ($(get precision "$line" | short))"
      echo "| $seed | $name | $shown | $(get cells "$line") | $(get receptors "$line") | $(get hit_rate "$line" | short) | $(get coverage "$line" | short) | ${kept:--} | ${m1:--} | ${m4:--} | $(get localisation_precision "$line" | short 4) | $(get localisation_recall "$line" | short 4) |"
      echo "$name $(get receptors "$line") ${kept:-NaN} ${m4:-NaN} $(get localisation_precision "$line")" >>"$work/sweep.dat"
    done
  done
done
{
  plot_head "$plots/receptors-sweep.png" \
    'Each internal sensor alone, auto and coarser precisions (seeds 1-3): kept at coverage 0.6' \
    'receptors' 'hits/pred at coverage 0.6; localisation precision'
  echo "set logscale x; set xrange [300:6000]; set yrange [0:1]; set key bottom right; set grid"
  echo "set object 1 rect from 300,0.55 to 1000,1 fc rgb '#ddffdd' fs solid 0.5 noborder behind"
  echo "plot '-' using 1:2 with points pt 7 lc 1 title 'laser: ratem, most confident', '-' using 1:2 with points pt 6 lc 1 title 'laser: markov-4 of the events, most confident', '-' using 1:2 with points pt 7 lc 2 title 'sonar: ratem, most confident', '-' using 1:2 with points pt 6 lc 2 title 'sonar: markov-4 of the events, most confident', '-' using 1:2 with points pt 2 lc 3 title 'laser: localisation precision'"
  for series in "laser 3" "laser 4" "sonar 3" "sonar 4" "laser 5"; do
    set -- $series
    awk -v m=$1 -v c=$2 '$1 == m && $c != "NaN" { print $2, $c }' "$work/sweep.dat"
    echo e
  done
} | gnuplot
echo
echo "The shaded region is the target (fewer than 1000 receptors, hits/pred >= 0.55 at 0.6)."
echo
echo "![receptors along the precision axis](plots/receptors-sweep.png)"
echo
echo "### Localisation: precision and recall over alpha_high"
echo
echo "ratem-world seed 1 (section 3's settings) and the Radish intel log, mapping.alpha_high from"
echo "0.65 to 0.93 (0.8 is the default; below 0.65 fusion.c_l = 0.3 breaks the bound of E14, above"
echo "about 0.94 nothing is recognised)."
echo
echo "| run | modality | alpha_high | loc. precision | loc. recall | recognised revisits / revisits |"
echo "|---|---|---|---|---|---|"
progress "precision / recall over alpha_high"
"$world" --seed 1 --duration 3600 --csv "$work/world1" 2>/dev/null
: >"$work/pr.dat"
for a in 0.65 0.7 0.8 0.9 0.93; do
  for input in world intel; do
    if [ $input = world ]; then
      args=($(world_in "$work/world1") "${world_args[@]}")
    else
      args=("${intel[@]}" --warmup 100)
    fi
    "$sim" "${args[@]}" --mapping.alpha_high=$a --json 2>/dev/null | rows | while read -r line; do
      name=$(get name "$line"); prec=$(get localisation_precision "$line"); rec=$(get localisation_recall "$line")
      [ -z "$prec" ] && continue
      echo "| $input | $name | $a | $(short 4 <<<"$prec") | $(short 4 <<<"$rec") | $(get revisits "$line") |"
      echo "$input-$name $a $prec $rec" >>"$work/pr.dat"
    done
  done
done
rm -rf "$work/world1"
{
  plot_head "$plots/localisation-pr.png" 'Localisation: precision and recall over alpha_high (0.65 to 0.93)' \
    'recall (recognised revisits / revisits)' 'precision (recognised within 1 m / recognised)'
  echo "set xrange [0:1]; set yrange [0:1.05]; set key bottom left; set grid"
  echo "set object 1 rect from 0.5,0.9 to 1,1.05 fc rgb '#ddffdd' fs solid 0.5 noborder behind"
  printf "plot"
  sep=""
  for series in $(cut -d' ' -f1 "$work/pr.dat" | sort -u); do
    printf "%s '-' using 1:2 with linespoints title '%s'" "$sep" "$series"
    sep=","
  done
  echo
  plot_series "$work/pr.dat" 4 3
} | gnuplot
echo
echo "The shaded corner is the target (precision >= 0.9 at recall >= 0.5)."
echo
echo "![precision and recall](plots/localisation-pr.png)"
echo
echo "On the tuning logs the precision moves localisation further than alpha_high does: the"
echo "Radish intel and ACES lasers on signed_pairs (the default before scan_match) at the"
echo "precision \"auto\" chooses and at others set by hand (\`--precision laser=P\`, after 100 events). known revisits is section 3's bound: the"
echo "revisits whose event had come within 1 m of them before. markov-4 / markov: what context"
echo "could add at that precision (section 4)."
echo
echo "| log | p | cells | receptors | events | revisits | loc. precision | loc. recall | known revisits | markov | event-acc | markov-4 / markov |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
progress "localisation on the logs along the precision axis"
for log in intel aces; do
  for p in 0.3 auto 0.15 0.1 0.07 0.05; do
    [ $log = intel ] && args=("${intel[@]}") || args=("${aces[@]}")
    "$sim" "${args[@]}" --warmup 100 --features laser=signed_pairs --precision laser=$p --json 2>/dev/null |
      rows | while read -r line; do
      shown=$p; [ $p = auto ] && shown="auto ($(get precision "$line" | short))"
      echo "| $log | $shown | $(get cells "$line") | $(get receptors "$line") | $(get events "$line") | $(get revisits "$line") | $(get localisation_precision "$line" | short 4) | $(get localisation_recall "$line" | short 4) | $(get localisation_known "$line" | short 4) | $(get markov_accuracy "$line" | short) | $(get event_accuracy "$line" | short) | $(ratio "$(get markov4_accuracy "$line")" "$(get markov_accuracy "$line")") |" |
        sed 's/|  |/| - |/g; s/|  |/| - |/g'  # a log too short to score: "-"
    done
  done
done
echo
echo "### Confidence of the predictions"
echo
echo "The confidence a result publishes with its prediction (docs/design.md 3i), against how"
echo "often that prediction came true: ratem-world seed 1 (section 3's run, after 300 events)"
echo "and the tuning logs at their defaults (after 100). \`scripts/bounds.py confidence TRACE\`"
echo "prints it; \"the most confident\" keeps only the predictions at or above a confidence, ties"
echo "together, so that a robot would keep them at that coverage. The confidence is the map's"
echo "own calibration of its evidence share, learned online; the plot leaves out bins of fewer"
echo "than 20 predictions."
echo
progress "confidence"
for run in "world 300" "intel 100" "aces 100" "uci 100"; do
  set -- $run
  echo "\`\`\`"
  echo "$1 (scripts/bounds.py confidence, warm-up $2):"
  ./scripts/bounds.py confidence "$work/$1.csv" --warmup "$2" | tee "$work/$1.confidence"
  echo "\`\`\`"
done
{
  echo "set terminal pngcairo size 640,480"
  echo "set output '$plots/confidence.png'"
  echo "set title 'Confidence against the share that came true (bins of >= 20)'"
  echo "set xlabel 'published confidence, calibrated by the map (mean of a bin of 0.1)'"
  echo "set ylabel 'share right'"
  echo "set xrange [0:1]; set yrange [0:1]; set key top left; set grid"
  echo "plot x with lines dt 2 title 'calibrated', '-' using 1:2 with linespoints title 'world laser', '-' using 1:2 with linespoints title 'world sonar', '-' using 1:2 with linespoints title 'intel laser'"
  for series in "world laser" "world sonar" "intel laser"; do
    set -- $series
    awk -v m="$2:" '$1 ~ /:$/ { on = ($1 == m) } on && $1 == "confidence" && $3 >= 20 { gsub(",", ""); print $6, $8 }' "$work/$1.confidence"
    echo e
  done
} | gnuplot
echo
echo "![confidence](plots/confidence.png)"
places_section
} >"$out"
cat "$out" docs/results-notes.md >"$work/new-results.md"
# A run that changes no figure keeps docs/results.md as it is, with its date,
# so that `git diff --exit-code docs/results.md` says whether a figure moved.
undated() { sed '/^for the seeds shown) on [0-9-]*; rerun it/d' "$1"; }
if [ -f docs/results.md ] && cmp -s <(undated "$work/new-results.md") <(undated docs/results.md); then
  echo "experiments: every figure as in docs/results.md; kept it with its date" >&2
else
  cp "$work/new-results.md" docs/results.md
fi
cat docs/results.md
