#!/usr/bin/env bash
# The served defaults against what they replaced, at one load: mmst-server (shipped model) in five
# configurations, ROUNDS rounds that alternate them, each round a fresh server and one closed-loop
# mmst-load run on loopback. The configurations:
#   before      the earlier defaults: exhaustive on-road search, greedy batching, fp32 generator
#   adaptive    the adaptive on-road search, greedy batching, fp32
#   fp32        the adaptive search, each worker its share of the queue, fp32
#   defaults    today's defaults: the same with the generator's precision picked by the CPU (auto:
#               bf16 where it has AVX512-BF16)
#   unbatched   today's defaults with --max-batch 1 (the tail batching must not make worse)
# Prints every run, the medians, and each configuration's per-round throughput and p99 ratios to
# `unbatched`. Usage: bench/served_defaults.sh [CONCURRENCY] [K] [ROUNDS] [SECONDS] (16 100 3 10)
# Env: WORKERS (default: all CPUs), OUT_DIR (reports; default a temporary folder).
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/serve_lib.sh  # bin, out (OUT_DIR or a temporary folder), port, load_args, load_round
load_args 10 "$@"
for r in $(seq 1 "$rounds"); do
  load_round before "$r" --onroad-search exhaustive --share-queue false --generator-precision fp32
  load_round adaptive "$r" --share-queue false --generator-precision fp32
  load_round fp32 "$r" --generator-precision fp32
  load_round defaults "$r"
  load_round unbatched "$r" --max-batch 1
done
/usr/bin/python3 bench/alternated_report.py "$out" "$rounds" before adaptive fp32 defaults unbatched \
  "concurrency $concurrency, k $k; the earlier defaults, the adaptive on-road search, its share of the queue, today's defaults (auto precision), --max-batch 1"
