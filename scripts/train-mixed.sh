#!/usr/bin/env bash
# Fine-tunes a model on free and dense traffic together (docs/DIAGNOSIS.md, "Dense traffic"): the
# benchmark's 19 generated training networks and the dense simulations of
# scripts/dense-traffic-experiment.sh, every window kept (queues and stopped cars in), then the
# shipped model's recipe (Adam, constant lr, ELBO and off-road 2 terms), a half-cosine anneal, the
# modes' temperature fitted on the benchmark's calib split, and both Berlin test splits scored as served.
# No real-world network goes into training.
# Usage: scripts/train-mixed.sh BENCH_DIR DENSE_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; DENSE_DIR: dense-traffic-experiment.sh output.
#   Env: BASE (model/weights/mmst-cpu-2026-12-22.mmst: the model it fine-tuned into the shipped one), EPOCHS (52: the
#   shipped model's; about an hour at 2 threads) x STEPS (500), ANNEAL (2), LR (3e-4), THREADS (2),
#   MMST (build/bin/mmst). Every stage resumes from its checkpoint when rerun.
# Writes OUT_DIR/mixed-train (the dataset), OUT_DIR/mixed.mmst (+ .log.jsonl, .state),
# OUT_DIR/mixed-annealed.mmst (calibrated), OUT_DIR/{all,std}/*.json and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: train-mixed.sh BENCH_DIR DENSE_DIR OUT_DIR}
dense=${2:?usage: train-mixed.sh BENCH_DIR DENSE_DIR OUT_DIR}
out=${3:?usage: train-mixed.sh BENCH_DIR DENSE_DIR OUT_DIR}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu-2026-12-22.mmst} epochs=${EPOCHS:-52} steps=${STEPS:-500} lr=${LR:-3e-4} threads=${THREADS:-2}
mkdir -p "$out"
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh

if [[ ! -f "$out/mixed-train/dataset.json" ]]; then
  mixed_train_args "$bench" "$dense"
  rm -rf "$out/mixed-train"
  "$mmst" data sumo "${args[@]}" --stride-steps 6 --min-travel 0 --out "$out/mixed-train" >"$out/mixed-train.txt"
fi
"$mmst" train --data "$out/mixed-train" --val "$bench/val" --init-from "$base" --optimizer adam --lr "$lr" \
  --elbo-weight 1 --offroad-weight 2 --epochs "$epochs" --max-steps "$steps" --seed 5 --threads "$threads" \
  --loader-threads 1 --resume --out "$out/mixed.mmst" >"$out/mixed.train.txt" 2>"$out/mixed.train.err"
"$mmst" train --data "$out/mixed-train" --val "$bench/val" --init-from "$out/mixed.mmst" --optimizer adam --lr "$lr" \
  --lr-schedule cosine --elbo-weight 1 --offroad-weight 2 --epochs "${ANNEAL:-2}" --max-steps "$steps" --seed 6 \
  --threads "$threads" --loader-threads 1 --resume --out "$out/mixed-annealed.mmst" >"$out/mixed-annealed.train.txt" \
  2>"$out/mixed-annealed.train.err"
[[ -f "$out/calibrated" ]] || {
  "$mmst" calibrate --model "$out/mixed-annealed.mmst" --data "$bench/calib" --out "$out/mixed-annealed.mmst" \
    --threads "$threads" >"$out/calibrate.txt" && touch "$out/calibrated"; }

score() {  # score NAME MODEL DATA OUT: as served (on-road preference 4), seed 7, every window
  mkdir -p "$4"
  [[ -f "$4/$1-samples.json" ]] || "$mmst" eval --data "$3" --seed 7 --max-samples 0 --threads "$threads" --model "$2" \
    --k 1,5,10 --onroad 4 --json "$4/$1-samples.json" --per-window "$4/$1-samples.jsonl" >/dev/null
  [[ -f "$4/$1-modes.json" ]] || "$mmst" eval --data "$3" --seed 7 --max-samples 0 --threads "$threads" --model "$2" \
    --k 1,6 --modes 200 --onroad 4 --json "$4/$1-modes.json" --per-window "$4/$1-modes.jsonl" >/dev/null
}
score mixed "$out/mixed-annealed.mmst" "$bench/test" "$out/std"
score base "$base" "$bench/test" "$out/std"
score mixed "$out/mixed-annealed.mmst" "$dense/bench/test" "$out/all"
score base "$base" "$dense/bench/test" "$out/all"
for split in std all; do
  data=$bench/test
  [[ $split == all ]] && data=$dense/bench/test
  [[ -f "$out/$split/cv.json" ]] || "$mmst" eval --data "$data" --baseline cv --k 1 --seed 7 --max-samples 0 \
    --json "$out/$split/cv.json" --per-window "$out/$split/cv.jsonl" >/dev/null
done
/usr/bin/python3 scripts/mixed_report.py "$out" "$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)" \
  >"$out/report.md"
cat "$out/report.md"
