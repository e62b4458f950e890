#!/usr/bin/env bash
# Controlled experiments on why MMST loses to its baselines (docs/DIAGNOSIS.md): every variant
# trains the `cpu` preset for the same budget (EPOCHS x STEPS steps of batch 64, Adam, seed 1, the
# same data) and is scored on the same Berlin test windows, so each row differs from the faithful
# one in the one thing its name says.
# Every variant is also scored with z fixed at the prior's mean (`mmst eval --latent-scale 0`).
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
  [displacements-elbo-offroad2]="--output-head displacements --elbo-weight 1 --offroad-weight 2"
  [displacements-elbo-offroad1]="--output-head displacements --elbo-weight 1 --offroad-weight 1"
  [cnn-encoder]="--map-encoder cnn"
  # The CNN encoder at the capsules' wall-clock: its steps are about 4x cheaper on this machine.
  [cnn-encoder-4x]="--map-encoder cnn --max-steps 800"
  [position-scale-1]="--position-scale 1"
  [position-scale-30]="--position-scale 30"
  [cosine]="--lr-schedule cosine"
  [lr-2e-3]="--lr 2e-3"
  # Batch size at the same number of windows seen (25,600 at the default budget).
  [batch-128]="--batch 128 --max-steps 100"
  [batch-16]="--batch 16 --max-steps 800"
  [n-8]="--n 8"
  [n-128]="--n 128"
)
order=(faithful sps no-map cnn-encoder cnn-encoder-4x position-scale-1 position-scale-30 cosine lr-2e-3 batch-16 batch-128 n-8
       n-128 displacements elbo displacements-elbo displacements-elbo-offroad1 displacements-elbo-offroad2
       displacements-elbo-offroad)
variants=("$@")
((${#variants[@]})) || variants=("${order[@]}")

run() {  # run VARIANT
  local v=$1
  local extra=${flags[$v]}
  # The defaults, unless the variant sets the flag itself.
  [[ "$extra" == *"--optimizer"* ]] || extra="--optimizer adam $extra"
  [[ "$extra" == *"--optimizer sps"* || "$extra" == *"--lr "* ]] || extra="--lr $lr $extra"
  [[ "$extra" == *"--max-steps"* ]] || extra="--max-steps $steps $extra"
  # shellcheck disable=SC2086
  "$mmst" train --data "$bench/train" --val "$bench/val" --preset cpu --epochs "$epochs" \
    --seed 1 --threads 1 --loader-threads 1 --resume $extra --out "$out/$v.mmst" >"$out/$v.train.txt" 2>&1
  # Samples, modes, and (is the latent used?) the same model with z fixed at the prior's mean.
  MMST=$mmst EVAL_SAMPLES=$eval_n THREADS=1 scripts/score.sh "$out/$v.mmst" "$bench/test" "$out/$v"
}
. scripts/runs_lib.sh  # run_named, cv_reference
run_named variant "${variants[@]}"
cv_reference "$mmst" "$bench/test" "$out" "$eval_n"
# Reference rows: the model shipped before these options (the faithful cpu preset, 12 epochs of SPS
# on the earlier, smaller train split) and the model shipped now (model/weights/mmst-cpu.mmst).
for ref in old-shipped:model/weights/mmst-cpu-faithful.mmst shipped:model/weights/mmst-cpu.mmst; do
  name=${ref%%:*} file=${ref#*:}
  [[ -f "$out/$name.eval.json" ]] && continue
  MMST=$mmst EVAL_SAMPLES=$eval_n THREADS=1 scripts/score.sh "$file" "$bench/test" "$out/$name"
  # Its whole training: a pretraining log beside it (a fine-tuned model) comes first.
  cat "${file%.mmst}.pretrain.log.jsonl" "$file.log.jsonl" >"$out/$name.mmst.log.jsonl" 2>/dev/null || true
done
/usr/bin/python3 scripts/diagnose_report.py "$out" old-shipped "${order[@]}" shipped >"$out/table.md"
cat "$out/table.md"
