#!/usr/bin/env bash
# The project's test command (README; .ci/run runs exactly this): installs what is missing,
# builds, runs every test through CTest, then replays a fixed sequence of fuzz inputs per target
# (fuzz/run.sh --ci) and runs the torch-free tests under ASan + UBSan (clang build in build-fuzz/).
# Prints the time of each stage.
#
# The container image (deploy.container: scripts/container.sh, about 20 minutes on a new machine)
# is built and run when its recipe changed: the Dockerfile, .dockerignore, the package list or
# container.sh itself, whose digest deploy/container.sha256 records as last checked. The code
# inside the image is the code the rest of the suite builds and tests. MMST_CONTAINER=1 runs it
# always, MMST_CONTAINER=0 never; `scripts/container.sh` alone is the same check.
set -euo pipefail
cd "$(dirname "$0")/.."
stages=()
stage() {  # stage NAME COMMAND...: runs it, records its time
  local name=$1 start=$SECONDS
  shift
  echo "== test.sh: $name"
  "$@"
  stages+=("$(printf '%-16s %5d s' "$name" $((SECONDS - start)))")
  echo "== test.sh: $name done in $((SECONDS - start)) s"
}
report() {
  echo "== test.sh: stage times"
  printf '   %s\n' "${stages[@]}"
}
trap report EXIT

stage install scripts/install-deps.sh
stage build scripts/build.sh
stage ctest ctest --test-dir "${BUILD_DIR:-build}" -j2 --output-on-failure --timeout 600 -LE container

recipe=$(scripts/container.sh --recipe-digest)
checked=$(cat deploy/container.sha256 2>/dev/null || true)
run_container=${MMST_CONTAINER:-}
if [[ -z "$run_container" ]]; then
  run_container=0
  [[ "$recipe" != "$checked" ]] && run_container=1
fi
if [[ "$run_container" == 1 ]]; then
  stage container ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -L container
  if [[ "$recipe" != "$checked" ]]; then
    echo "test.sh: the image's recipe changed and its check passed; record it: echo $recipe > deploy/container.sha256"
  fi
else
  echo "== test.sh: container: recipe unchanged since its last check ($recipe), skipped (MMST_CONTAINER=1 runs it)"
fi

if command -v clang++-14 >/dev/null; then
  stage fuzz fuzz/run.sh --ci  # fixed seed and run counts: the same verdict every time
  # The sanitizer subset CI has time for: the torch-free suite (features, scene readers, datasets,
  # metrics) under ASan + UBSan. The whole suite: scripts/sanitize.sh (docs/RELIABILITY.md).
  stage sanitize env TARGETS="features_tests server_tests" LABEL=torch_free scripts/sanitize.sh
fi
