#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer: a clang build with
# MMST_FUZZ=ON (which implies MMST_SANITIZE; the same build dir as fuzz/run.sh, so one build serves
# both), then CTest on it. Any sanitizer report fails the test that triggered it.
# Usage: scripts/sanitize.sh [CTEST_REGEX]   (default: every test)
# Env: BUILD_DIR (default build-fuzz), JOBS (default 2); TARGETS (default: all) builds only those;
#      LABEL runs only the tests with that CTest label (CI: TARGETS=features_tests LABEL=torch_free).
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
build=${BUILD_DIR:-build-fuzz}
regex=${1:-.}
CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMMST_FUZZ=ON \
  -DMMST_BUILD_TESTS=ON -DMMST_BUILD_BENCH=OFF >/dev/null
targets=()
for t in ${TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j"${JOBS:-2}" "${targets[@]}"
# No leak checks: LibTorch and gRPC keep process-lifetime statics. halt_on_error: the first report fails the test.
export ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
label=()
[[ -n "${LABEL:-}" ]] && label=(-L "$LABEL")
ctest --test-dir "$build" -R "$regex" "${label[@]}" --output-on-failure -j"${JOBS:-2}"
