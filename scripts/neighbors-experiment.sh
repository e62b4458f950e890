#!/usr/bin/env bash
# The neighbours layer as a controlled experiment (docs/DIAGNOSIS.md, "Neighbours"): two arms
# continue the shipped model's training from its weights for the same steps, data order, seed and
# recipe (constant lr), then each is annealed alike (a fresh Adam, lr falling along a half cosine
# over ANNEAL x 500 steps, as the shipped model's last stage was); one arm grows the model by the
# neighbours layer (`--neighbors`), the other does not. Both annealed models are scored on the Berlin test split as the server answers (on-road preference ONROAD): samples at
# k = 1, 5, 10, weighted modes of 200 draws at k = 1 and 6 (top mode, brier-minFDE_6, the top
# mode's ECE), constant velocity, and every window's figures split by the vehicle ahead in the
# lane (none within 40 m / 15 - 40 m / under 15 m, from the scene's own tracks).
# Usage: scripts/neighbors-experiment.sh BENCH_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (its datasets with scenes).
#   Env: EPOCHS (6) x STEPS (500) steps per arm, ANNEAL (2) epochs of annealing, LR (3e-4), JOBS (2: both arms at once, 1 thread
#   each), BASE (model/weights/mmst-cpu.mmst), ONROAD (4), EVAL_SAMPLES (0: every test window),
#   MMST (build/bin/mmst), NO_REPORT (set: no report.md). An arm whose checkpoint exists resumes (--resume) to EPOCHS.
# Writes OUT_DIR/{control,neighbors}.mmst (+ .log.jsonl, .state), OUT_DIR/*.json, *.jsonl and
# OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: neighbors-experiment.sh BENCH_DIR OUT_DIR}
out=${2:?usage: neighbors-experiment.sh BENCH_DIR OUT_DIR}
mmst=${MMST:-build/bin/mmst}
epochs=${EPOCHS:-6} steps=${STEPS:-500} lr=${LR:-3e-4} jobs=${JOBS:-2} onroad=${ONROAD:-4}
base=${BASE:-model/weights/mmst-cpu.mmst} eval_n=${EVAL_SAMPLES:-0}
mkdir -p "$out"
threads=$((jobs > 1 ? 1 : 2))

arm() {  # arm NAME FLAGS...: the shipped fine-tune's recipe (ELBO, off-road 2, Adam), constant lr
  local name=$1; shift
  "$mmst" train --data "$bench/train" --val "$bench/val" --init-from "$base" --optimizer adam --lr "$lr" \
    --elbo-weight 1 --offroad-weight 2 --epochs "$epochs" --max-steps "$steps" --seed 3 --threads "$threads" \
    --loader-threads 1 --resume --out "$out/$name.mmst" "$@" >"$out/$name.train.txt" 2>"$out/$name.train.err"
}
anneal() {  # anneal NAME: NAME.mmst's weights, a fresh Adam, lr to 0 along a half cosine
  "$mmst" train --data "$bench/train" --val "$bench/val" --init-from "$out/$1.mmst" --optimizer adam --lr "$lr" \
    --lr-schedule cosine --elbo-weight 1 --offroad-weight 2 --epochs "${ANNEAL:-2}" --max-steps "$steps" --seed 4 \
    --threads "$threads" --loader-threads 1 --resume --out "$out/$1-annealed.mmst" >"$out/$1-annealed.train.txt" \
    2>"$out/$1-annealed.train.err"
}
if ((jobs > 1)); then
  { arm control && anneal control; } & { arm neighbors --neighbors && anneal neighbors; } & wait
else
  arm control && anneal control
  arm neighbors --neighbors && anneal neighbors
fi

evaluate() {  # evaluate NAME ARGS...
  local name=$1; shift
  [[ -f "$out/$name.json" ]] || "$mmst" eval --data "$bench/test" --seed 7 --max-samples "$eval_n" --threads 2 \
    --json "$out/$name.json" --per-window "$out/$name.jsonl" "$@" >/dev/null
}
for name in control neighbors; do
  evaluate "$name-samples" --model "$out/$name-annealed.mmst" --k 1,5,10 --onroad "$onroad"
  evaluate "$name-modes" --model "$out/$name-annealed.mmst" --k 1,6 --modes 200 --onroad "$onroad"
done
# Ablation: the neighbours arm on empty roads (its layer left blank): what the layer itself brings.
evaluate neighbors-hidden-samples --model "$out/neighbors-annealed.mmst" --k 1,5,10 --onroad "$onroad" --no-neighbors
evaluate neighbors-hidden-modes --model "$out/neighbors-annealed.mmst" --k 1,6 --modes 200 --onroad "$onroad" --no-neighbors
evaluate cv --baseline cv --k 1
[[ -n "${NO_REPORT:-}" ]] && exit 0  # a caller adds arms of its own to the report
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 scripts/neighbors_report.py "$out" "$machine" >"$out/report.md"
cat "$out/report.md"
