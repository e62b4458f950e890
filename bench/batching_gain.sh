#!/usr/bin/env bash
# What dynamic batching gains at one load: mmst-server (shipped model) with the default batching
# (--max-batch 32, no queue delay, each worker its share of the queue, the default cap on draws)
# against unbatched (--max-batch 1), ROUNDS rounds that alternate the two, each round a fresh
# server and one closed-loop mmst-load run on loopback.
# Prints every run, then the median throughput of each mode and the median of the per-round ratios.
# Usage: bench/batching_gain.sh [CONCURRENCY] [K] [ROUNDS] [SECONDS]   (defaults 16 100 3 8)
# Env: WORKERS (default: all CPUs), OUT_DIR (reports; default a temporary folder).
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/serve_lib.sh  # bin, out (OUT_DIR or a temporary folder), port, load_args, load_round
load_args 8 "$@"
for r in $(seq 1 "$rounds"); do
  load_round batched "$r" --max-queue-delay-us 0 --max-batch 32
  load_round none "$r" --max-queue-delay-us 0 --max-batch 1
done
/usr/bin/python3 bench/alternated_report.py "$out" "$rounds" batched none \
  "concurrency $concurrency, k $k; the default batching (--max-batch 32) against none (--max-batch 1)"
