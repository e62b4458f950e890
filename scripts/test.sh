#!/usr/bin/env bash
# The project's test command (README; .ci/run runs exactly this): installs what is missing,
# builds, and runs every test through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
ctest --test-dir "${BUILD_DIR:-build}" -j2 --output-on-failure --timeout 600
