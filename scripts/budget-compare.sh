#!/usr/bin/env bash
# MMST against its learned baselines at the same wall-clock budget: each model trains from scratch
# on the same data, with the same threads, for MINUTES of training (`mmst train --max-minutes`,
# checkpointed every epoch), then all are scored on the same Berlin test windows. Runs resume: a
# rerun with a larger MINUTES trains each model on to the new budget, so the comparison can grow
# over several sessions.
# Usage: scripts/budget-compare.sh BENCH_DIR OUT_DIR [MODEL...]   (default: mmst covernet4 mtp16)
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (train/, val/, test/)
#   Env: MINUTES (20: training minutes per model, in all), JOBS (2 at a time), THREADS (1 LibTorch
#   thread per run), EVAL_SAMPLES (2000 test windows), MMST (build/bin/mmst).
# Writes OUT_DIR/MODEL.mmst (+ .log.jsonl, .state), MODEL.eval.json (MMST also .modes.json) and
# OUT_DIR/table.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: budget-compare.sh BENCH_DIR OUT_DIR [MODEL...]}
out=${2:?usage: budget-compare.sh BENCH_DIR OUT_DIR [MODEL...]}
shift 2
mmst=${MMST:-build/bin/mmst}
minutes=${MINUTES:-20} jobs=${JOBS:-2} threads=${THREADS:-1} eval_n=${EVAL_SAMPLES:-2000}
mkdir -p "$out"

# The shipped MMST's recipe (docs/DIAGNOSIS.md) and the baselines of docs/RESULTS.md.
baseline=(--optimizer adam --lr 5e-4 --backbone resnet18 --backbone-width 64 --hidden 4096)
declare -A flags=(
  [mmst]="--output-head displacements --elbo-weight 1 --optimizer adam --lr 5e-4"
  [covernet4]="--kind covernet --epsilon 4 ${baseline[*]}"
  [mtp16]="--kind mtp --modes 16 ${baseline[*]}"
)
order=(mmst covernet4 mtp16)
models=("$@")
((${#models[@]})) || models=("${order[@]}")

trained_seconds() {  # seconds of training in MODEL's log so far
  [[ -f "$out/$1.mmst.log.jsonl" ]] || { echo 0; return; }
  /usr/bin/python3 -c 'import json, sys; print(int(sum(json.loads(l).get("seconds", 0) for l in open(sys.argv[1]) if l.strip())))' \
    "$out/$1.mmst.log.jsonl"
}

run() {  # run MODEL: train on to the budget, then score
  local m=$1 left
  left=$((minutes * 60 - $(trained_seconds "$m")))
  if ((left > 0)); then
    # shellcheck disable=SC2086
    "$mmst" train --data "$bench/train" --val "$bench/val" --preset cpu --epochs 10000 --max-steps 500 --seed 1 \
      --threads "$threads" --loader-threads 1 --resume --max-minutes "$(awk -v s="$left" 'BEGIN { print s / 60 }')" \
      ${flags[$m]} --out "$out/$m.mmst" >>"$out/$m.train.txt" 2>&1
  fi
  [[ -f "$out/$m.eval.json" && "$out/$m.eval.json" -nt "$out/$m.mmst" ]] && return
  if [[ $m == mmst ]]; then
    MMST=$mmst EVAL_SAMPLES=$eval_n THREADS=$threads scripts/score.sh "$out/$m.mmst" "$bench/test" "$out/$m"
  else  # the baselines' own modes, ranked
    "$mmst" eval --model "$out/$m.mmst" --data "$bench/test" --k 1,5,10,20 --max-samples "$eval_n" --threads "$threads" \
      --json "$out/$m.eval.json" >"$out/$m.eval.txt" 2>&1
  fi
}
. scripts/runs_lib.sh  # run_named, cv_reference
run_named model "${models[@]}"
# Reference: the shipped model (its own, longer budget: docs/DIAGNOSIS.md) on the same windows.
shipped=${SHIPPED:-model/weights/mmst-cpu.mmst}
if [[ ! -f "$out/shipped.eval.json" || "$out/shipped.eval.json" -ot "$shipped" ]]; then
  MMST=$mmst EVAL_SAMPLES=$eval_n THREADS=$threads scripts/score.sh "$shipped" "$bench/test" "$out/shipped"
  # Its whole training: a pretraining log beside it (a fine-tuned model) comes first.
  cat "${shipped%.mmst}.pretrain.log.jsonl" "$shipped.log.jsonl" >"$out/shipped.mmst.log.jsonl" 2>/dev/null || true
fi
cv_reference "$mmst" "$bench/test" "$out" "$eval_n"
{
  echo "Budget: $minutes training minutes per model, $threads LibTorch thread(s), $jobs run(s) at a time;"
  echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1); $(date -u +%Y-%m-%d)."
  echo
  /usr/bin/python3 scripts/diagnose_report.py "$out" "${order[@]}" shipped
} >"$out/table.md"
cat "$out/table.md"
