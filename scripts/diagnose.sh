#!/usr/bin/env bash
# Controlled experiments on why MMST loses to its baselines (docs/DIAGNOSIS.md): every variant
# trains the `cpu` preset for the same budget (EPOCHS x STEPS steps of batch 64, Adam, seed 1, the
# same data) and is scored on the same Berlin test windows, so each row differs from the faithful
# one in the one thing its name says.
# Usage: scripts/diagnose.sh BENCH_DIR OUT_DIR [VARIANT...]   (default: every variant)
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (train/, val/, test/)
#   Env: EPOCHS (2), STEPS (200), LR (5e-4), EVAL_SAMPLES (2000 test windows), JOBS (2 at a time,
#   1 LibTorch thread each), MMST (build/bin/mmst).
# Writes OUT_DIR/VARIANT.mmst (+ .log.jsonl), OUT_DIR/VARIANT.eval.json and OUT_DIR/table.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: diagnose.sh BENCH_DIR OUT_DIR [VARIANT...]}
out=${2:?usage: diagnose.sh BENCH_DIR OUT_DIR [VARIANT...]}
shift 2
mmst=${MMST:-build/bin/mmst}
epochs=${EPOCHS:-2} steps=${STEPS:-200} lr=${LR:-5e-4} eval_n=${EVAL_SAMPLES:-2000} jobs=${JOBS:-2}
mkdir -p "$out"

# name -> extra `mmst train` flags (empty: the faithful cpu preset with Adam)
declare -A flags=(
  [faithful]=""
  [sps]="--optimizer sps"
  [displacements]="--output-head displacements"
  [elbo]="--elbo-weight 1"
  [displacements-elbo]="--output-head displacements --elbo-weight 1"
  [no-map]="--map-input none"
  [displacements-elbo-offroad]="--output-head displacements --elbo-weight 1 --offroad-weight 5"
)
order=(faithful sps no-map displacements elbo displacements-elbo displacements-elbo-offroad)
variants=("$@")
((${#variants[@]})) || variants=("${order[@]}")

run() {  # run VARIANT
  local v=$1
  local extra=${flags[$v]}
  [[ "$extra" == *"--optimizer"* ]] || extra="--optimizer adam --lr $lr $extra"
  # shellcheck disable=SC2086
  "$mmst" train --data "$bench/train" --val "$bench/val" --preset cpu --epochs "$epochs" --max-steps "$steps" \
    --seed 1 --threads 1 --loader-threads 1 --resume $extra --out "$out/$v.mmst" >"$out/$v.train.txt" 2>&1
  "$mmst" eval --model "$out/$v.mmst" --data "$bench/test" --k 1,5,10,20 --max-samples "$eval_n" --threads 1 \
    --json "$out/$v.eval.json" >"$out/$v.eval.txt" 2>&1
  "$mmst" eval --model "$out/$v.mmst" --data "$bench/test" --k 1,5,10 --modes 200 --max-samples "$eval_n" \
    --threads 1 --json "$out/$v.modes.json" >"$out/$v.modes.txt" 2>&1
}
i=0
for v in "${variants[@]}"; do
  [[ -n "${flags[$v]+x}" ]] || { echo "diagnose: unknown variant '$v' (known: ${order[*]})" >&2; exit 2; }
  run "$v" &
  if ((++i % jobs == 0)); then wait; fi
done
wait
[[ -f "$out/cv.eval.json" ]] || "$mmst" eval --baseline cv --data "$bench/test" --k 1 --max-samples "$eval_n" \
  --json "$out/cv.eval.json" >/dev/null 2>&1
# Reference rows: the model shipped before these options (the faithful cpu preset, 12 epochs of SPS
# on the earlier, smaller train split) and the model shipped now (model/weights/mmst-cpu.mmst).
for ref in old-shipped:model/weights/mmst-cpu-faithful.mmst shipped:model/weights/mmst-cpu.mmst; do
  name=${ref%%:*} file=${ref#*:}
  [[ -f "$out/$name.eval.json" ]] && continue
  "$mmst" eval --model "$file" --data "$bench/test" --k 1,5,10,20 --max-samples "$eval_n" --threads 1 \
    --json "$out/$name.eval.json" >/dev/null 2>&1
  "$mmst" eval --model "$file" --data "$bench/test" --k 1,5,10 --modes 200 --max-samples "$eval_n" --threads 1 \
    --json "$out/$name.modes.json" >/dev/null 2>&1
  cp "$file.log.jsonl" "$out/$name.mmst.log.jsonl" 2>/dev/null || true
done
/usr/bin/python3 scripts/diagnose_report.py "$out" old-shipped "${order[@]}" shipped >"$out/table.md"
cat "$out/table.md"
