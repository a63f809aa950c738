#!/usr/bin/env bash
# The main job: builds ratem, then runs the paper's three simulated
# experiments (section 5-1) in virtual time and prints the paper's figure
# next to ours. Extra arguments go to every ratem-sim call (e.g. --seed 4).
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/build.sh --target ratem-sim
sim=build/daemons/ratem-sim

echo "== random sequence of 10 events (warm-up 1000 events)"
"$sim" --scenario random --warmup 1000 "$@"
echo
echo "== perfectly predictable cycle of 10 events (warm-up 30 events)"
"$sim" --scenario predictable --warmup 30 "$@"
echo
echo "== bifurcation: A leads, B sees the same events 0.3 intervals later (warm-up 500 events)"
"$sim" --scenario bifurcation --warmup 500 "$@"
