#!/usr/bin/env bash
# Builds ratem and runs every test (ctest). This is what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/build.sh
cd build
ctest --output-on-failure -j "$(nproc)" --timeout 600 "$@"
