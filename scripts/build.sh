#!/usr/bin/env bash
# Installs what is missing, then configures and builds ratem into build/.
# Usage: scripts/build.sh [cmake --build arguments, e.g. --target ratem-sim]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/ccache.sh

./scripts/deps.sh
build_type=${RATEM_BUILD_TYPE:-RelWithDebInfo}
cmake -S . -B build -DCMAKE_BUILD_TYPE="$build_type" -DRATEM_WERROR=ON >/dev/null
cmake --build build -j "$(nproc)" "$@"
