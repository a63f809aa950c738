#!/usr/bin/env bash
# Turns a ratem-sim --trace CSV (events or samples) into a PNG like the
# paper's figures 1-3: for each modality, the winner's activity at each local
# event (dots) and H(t), the share of hits among the predictions of the last
# W events (line).
# Usage: scripts/plot-trace.sh TRACE.csv OUT.png [TITLE] [W=100]
set -euo pipefail
if [ $# -lt 2 ] || [ $# -gt 4 ]; then
  echo "usage: scripts/plot-trace.sh TRACE.csv OUT.png [TITLE] [W=100]" >&2
  exit 2
fi
trace=$1
out=$2
title=${3:-$(basename "$trace")}
window=${4:-100}
command -v gnuplot >/dev/null || { echo "plot-trace: gnuplot is not installed (scripts/deps.sh installs gnuplot-nox)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One file per modality: t activity H, with H over the last W events; and one
# summary line per modality over all the events of the trace (warm-up
# included): coverage is predictions / events, event-acc the events whose
# standing forecast named the right next event / events (docs/design.md 3e;
# for a trace without the forecast_event column, that of older builds, the
# events whose prediction did; "-" without either column).
awk -F, -v W="$window" -v dir="$work" '
  NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; has_pe = ("predicted_event" in col); has_fe = ("forecast_event" in col); next }
  {
    m = $(col["modality"]); t = $(col["t"]); a = $(col["activity"])
    p = $(col["predicted"]) + 0; h = $(col["hit"]) + 0
    n[m]++; k = n[m] % W
    preds[m] += p - (n[m] > W ? oldp[m, k] : 0); hits[m] += h - (n[m] > W ? oldh[m, k] : 0)
    oldp[m, k] = p; oldh[m, k] = h
    H = preds[m] > 0 ? hits[m] / preds[m] : 0
    total_p[m] += p; total_h[m] += h
    if (has_fe) { if ($(col["forecast_event"]) == $(col["event"])) total_e[m]++ }
    else if (has_pe && p && $(col["predicted_event"]) == $(col["event"])) total_e[m]++
    if (!(m in seen)) { seen[m] = 1; order[++count] = m }
    print t, a, H > (dir "/" m ".dat")
  }
  END {
    for (i = 1; i <= count; i++) {
      m = order[i]
      print m > (dir "/modalities")
      cov = total_p[m] / n[m]
      print sprintf("%.3f", cov) > (dir "/" m ".coverage")
      printf "%s: events %d  predictions %d  hits %d  hits/pred %s  coverage %.4f  event-acc %s\n", \
        m, n[m], total_p[m], total_h[m], \
        (total_p[m] > 0 ? sprintf("%.4f", total_h[m] / total_p[m]) : "-"), cov, \
        (has_pe || has_fe ? sprintf("%.4f", total_e[m] / n[m]) : "-") > (dir "/summary")
    }
  }' "$trace"

modalities=$(cat "$work/modalities")
count=$(wc -l < "$work/modalities")
{
  echo "set terminal pngcairo size 1200,$((260 * count + 60)) font 'Sans,10'"
  echo "set output '$out'"
  echo "set multiplot layout $count,1 title '$title'"
  echo "set yrange [0:1.05]"
  echo "set ylabel 'activity, H(t)'"
  echo "set key outside right"
  for m in $modalities; do
    echo "set title '$m (coverage $(cat "$work/$m.coverage"): predictions / events)'"
    echo "plot '$work/$m.dat' using 1:2 with points pt 7 ps 0.3 lc rgb '#888888' title 'activity', \\"
    echo "     '' using 1:3 with lines lw 2 lc rgb '#c03030' title 'H(t), last $window events'"
  done
  echo "unset multiplot"
} > "$work/plot.gp"
gnuplot "$work/plot.gp"
echo "wrote $out"
cat "$work/summary"
