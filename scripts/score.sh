#!/usr/bin/env bash
# Scores one MMST checkpoint on a test split the way docs/DIAGNOSIS.md and docs/RESULTS.md report it:
#   PREFIX.eval.json    k samples, k = 1, 5, 10, 20
#   PREFIX.modes.json   k weighted modes (1, 5, 10) clustered from 200 draws
#   PREFIX.zfixed.json  the single trajectory with z at the prior's mean
# Usage: scripts/score.sh MODEL TEST_DIR PREFIX [EXTRA_EVAL_FLAGS...]   (extra flags go to every
# `mmst eval`, e.g. --onroad 4). Env: MMST (default build/bin/mmst), EVAL_SAMPLES (default 2000
# windows; 0 = the whole split), THREADS (default 1).
set -euo pipefail
[[ $# -ge 3 ]] || { echo "usage: $0 MODEL TEST_DIR PREFIX [EXTRA_EVAL_FLAGS...]" >&2; exit 2; }
model=$1 test=$2 prefix=$3
shift 3
mmst=${MMST:-build/bin/mmst}
common=(--model "$model" --data "$test" --max-samples "${EVAL_SAMPLES:-2000}" --threads "${THREADS:-1}" "$@")
"$mmst" eval "${common[@]}" --k 1,5,10,20 --json "$prefix.eval.json" >"$prefix.eval.txt" 2>&1
"$mmst" eval "${common[@]}" --k 1,5,10 --modes 200 --json "$prefix.modes.json" >"$prefix.modes.txt" 2>&1
"$mmst" eval "${common[@]}" --k 1 --latent-scale 0 --json "$prefix.zfixed.json" >"$prefix.zfixed.txt" 2>&1
