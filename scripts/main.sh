#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install every package, build, then run.
# Today that is the model layer (issue 2): it builds both presets and prints their parameter
# counts. The gRPC service and the shipped trained model arrive with their own issues (README,
# "Status"); this script will then start the service and answer a real request.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
bin=${BUILD_DIR:-build}/bin
"$bin/mmst" info --preset paper | tail -n 1
"$bin/mmst" info --preset cpu | tail -n 1
