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
concurrency=${4:-16} k=${5:-100} rounds=${6:-3} seconds=${7:-15}
. bench/serve_lib.sh  # bin, out (OUT_DIR or a temporary folder), port
run() {  # run NAME MODEL ROUND
  serve_start "$1-$3" --model "$2"
  "$bin/mmst-load" --target "127.0.0.1:$port" --concurrency "$concurrency" --duration "$seconds" --k "$k" \
    --dataset "$dataset" --mix "${MIX:-200}" --deadline-ms 10000 --json "$out/$1-$3.json" >/dev/null
  serve_stop
}
for r in $(seq 1 "$rounds"); do
  run with "$with" "$r"
  run without "$without" "$r"
done
/usr/bin/python3 bench/alternated_report.py "$out" "$rounds" with without \
  "concurrency $concurrency, k $k; a model reading the neighbours (with) against one that does not (without), the same requests"
