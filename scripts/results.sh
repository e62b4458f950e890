#!/usr/bin/env bash
# Reruns every result in docs/RESULTS.md from nothing: the SUMO benchmark, training of the cpu
# preset, evaluation of MMST and the baselines on the held-out Berlin test split, and the report.
# Usage: scripts/results.sh [WORK_DIR]   (default /tmp/mmst-results)
# Env: EPOCHS (default 12), MODEL=FILE to evaluate an already trained checkpoint instead of training.
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/tmp/mmst-results}
mmst=${MMST:-build/bin/mmst}
epochs=${EPOCHS:-12}
mkdir -p "$work/eval"
t0=$(date +%s)
scripts/make-sumo-benchmark.sh "$work/bench" >"$work/bench.log" 2>&1
t1=$(date +%s)
model=${MODEL:-}
if [[ -z "$model" ]]; then
  model="$work/mmst-cpu.mmst"
  "$mmst" train --data "$work/bench/train" --val "$work/bench/val" --preset cpu --epochs "$epochs" --seed 1 \
    --out "$model" --resume 2>"$work/train.err" | tee "$work/train.log"
fi
t2=$(date +%s)
ks=1,5,10,20,50,100,200
"$mmst" eval --model "$model" --data "$work/bench/test" --k "$ks" --seed 7 --json "$work/eval/mmst.json" 2>/dev/null
"$mmst" eval --baseline cv --data "$work/bench/test" --k "$ks" --json "$work/eval/cv.json" 2>/dev/null
"$mmst" eval --baseline oracle --data "$work/bench/test" --k "$ks" --json "$work/eval/oracle.json" 2>/dev/null
# The paper's figures 3 and 4: k from 2^4 to 2^13, on the first 500 test samples.
"$mmst" eval --model "$model" --data "$work/bench/test" --k 16,32,64,128,256,512,1024,2048,4096,8192 --seed 7 \
  --max-samples 500 --json "$work/eval/mmst-large-k.json" 2>/dev/null
t3=$(date +%s)
cat >"$work/timing.json" <<JSON
{"benchmark_s": $((t1 - t0)), "training_s": $((t2 - t1)), "evaluation_s": $((t3 - t2)), "total_s": $((t3 - t0)),
 "machine": "$(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo), $(lscpu | sed -n 's/^Model name: *//p' | head -1)",
 "date": "$(date -u +%Y-%m-%d)", "model": "$model", "epochs": $epochs}
JSON
/usr/bin/python3 scripts/results_report.py "$work" > docs/RESULTS.md
echo "wrote docs/RESULTS.md ($((t3 - t0)) s)"
