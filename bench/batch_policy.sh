#!/usr/bin/env bash
# Batch limits at one load: mmst-server (shipped model, today's defaults otherwise) with the batch's
# draws capped at D for each D in DRAWS, against the defaults and --max-batch 1, ROUNDS rounds that
# alternate them, each round a fresh server and one closed-loop mmst-load run on loopback. A batch's
# draws are counted as the scheduler counts them (k, or a modes request's draws, times the on-road
# preference's candidates: 400 an agent at k = 100, 40 at k = 10), so a cap on them limits batches
# of large-k requests, where the generator's work grows with the draws and company saves nothing,
# and leaves small-k batches as they are.
# Prints every run, the medians, and each configuration's per-round throughput and p99 ratios to
# `unbatched`. Usage: bench/batch_policy.sh [CONCURRENCY] [K] [ROUNDS] [SECONDS] (16 100 3 10)
# Env: DRAWS (caps to try, default "4096 2048 1200"), WORKERS (default: all CPUs), OUT_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
read -r -a caps <<<"${DRAWS:-4096 2048 1200}"
. bench/serve_lib.sh  # bin, out (OUT_DIR or a temporary folder), port, load_args, load_round
load_args 10 "$@"
for r in $(seq 1 "$rounds"); do
  load_round defaults "$r"
  for d in "${caps[@]}"; do load_round "draws-$d" "$r" --max-batch-draws "$d"; done
  load_round unbatched "$r" --max-batch 1
done
/usr/bin/python3 bench/alternated_report.py "$out" "$rounds" defaults "${caps[@]/#/draws-}" unbatched \
  "concurrency $concurrency, k $k; today's defaults, a batch's draws capped at ${caps[*]}, --max-batch 1"
