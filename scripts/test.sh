#!/usr/bin/env bash
# The project's test command (README; .ci/run runs exactly this): installs what is missing,
# builds, runs every test through CTest (the container build among them, when buildah is
# installed), then replays a fixed sequence of fuzz inputs per target (fuzz/run.sh --ci) and runs
# the torch-free tests under ASan + UBSan (clang build in build-fuzz/).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
ctest --test-dir "${BUILD_DIR:-build}" -j2 --output-on-failure --timeout 600
if command -v clang++-14 >/dev/null; then
  fuzz/run.sh --ci  # fixed seed and run counts: the same verdict every time
  # The sanitizer subset CI has time for: the torch-free suite (features, scene readers, datasets,
  # metrics) under ASan + UBSan. The whole suite: scripts/sanitize.sh (docs/RELIABILITY.md).
  TARGETS=features_tests LABEL=torch_free scripts/sanitize.sh
fi
