#!/usr/bin/env bash
# Configures and builds everything into build/ (Release, ccache when present).
# Usage: scripts/build.sh [extra cmake args...]   Env: BUILD_DIR (default build), JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
# ccache hits across checkouts in different folders (CI clones afresh each time).
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
generator=()
if command -v ninja >/dev/null && [[ ! -f "$BUILD_DIR/CMakeCache.txt" ]]; then generator=(-G Ninja); fi
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "${generator[@]}" "$@"
cmake --build "$BUILD_DIR" -j"${JOBS:-2}"
