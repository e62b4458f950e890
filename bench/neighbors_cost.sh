#!/usr/bin/env bash
# What reading the neighbours costs the service: mmst-server with a model that reads the
# neighbours layer against one that does not (the same architecture otherwise), both sent the
# same requests with their neighbours (a dataset mix of `mmst-load --dataset`), ROUNDS rounds that
# alternate the two, each round a fresh server and one closed-loop mmst-load run on loopback.
# Prints every run, the medians, and the median of the per-round ratios.
# Usage: bench/neighbors_cost.sh WITH.mmst WITHOUT.mmst DATASET [CONCURRENCY] [K] [ROUNDS] [SECONDS]
#   (defaults 16 100 3 15). Env: MIX (requests in the mix, 200), OUT_DIR (reports; a temporary folder).
set -euo pipefail
cd "$(dirname "$0")/.."
with=${1:?usage: neighbors_cost.sh WITH.mmst WITHOUT.mmst DATASET [C] [K] [ROUNDS] [SECONDS]}
without=${2:?usage: neighbors_cost.sh WITH.mmst WITHOUT.mmst DATASET}
dataset=${3:?usage: neighbors_cost.sh WITH.mmst WITHOUT.mmst DATASET}
. bench/serve_lib.sh  # bin, out (OUT_DIR or a temporary folder), port, load_args, load_round
load_args 15 "${@:4}"
for r in $(seq 1 "$rounds"); do
  load_round with "$r" --model "$with" -- --dataset "$dataset" --mix "${MIX:-200}"
  load_round without "$r" --model "$without" -- --dataset "$dataset" --mix "${MIX:-200}"
done
/usr/bin/python3 bench/alternated_report.py "$out" "$rounds" with without \
  "concurrency $concurrency, k $k; a model reading the neighbours (with) against one that does not (without), the same requests"
