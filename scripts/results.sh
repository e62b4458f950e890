#!/usr/bin/env bash
# Reruns every result in docs/RESULTS.md from nothing: the SUMO benchmark; training of MMST (cpu
# preset), of the Table I (MoN n) and Table II (distance) ablations, of MTP and CoverNet; their
# evaluation on the held-out Berlin test split; the figures; the report. Reruns resume: every
# training run continues from its last checkpoint, finished runs are kept.
# Usage: scripts/results.sh [WORK_DIR]   (default /tmp/mmst-results)
# Env: EPOCHS (MMST, default 12); MODEL=FILE evaluates that MMST checkpoint instead of training one;
#      ABLATION_EPOCHS / ABLATION_STEPS (default 2 epochs of at most 200 steps);
#      ABLATION_OPTIONS: the training options every ablation shares (default: the shipped model's
#      recipe, the displacement head with the ELBO term beside MoN and Adam; "" for the paper's
#      faithful `cpu` preset with SPS); BASELINE_EPOCHS / BASELINE_STEPS (default: the ablations'
#      schedule, so MTP and CoverNet compare with the n = 32 run at equal budget); BACKBONE
#      (resnet18) / BACKBONE_WIDTH (64); THREADS: LibTorch threads of every run (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/tmp/mmst-results}
mmst=${MMST:-build/bin/mmst}
epochs=${EPOCHS:-12}
ab_epochs=${ABLATION_EPOCHS:-2}
ab_steps=${ABLATION_STEPS:-200}
bl_epochs=${BASELINE_EPOCHS:-$ab_epochs}
bl_steps=${BASELINE_STEPS:-$ab_steps}
backbone=${BACKBONE:-resnet18}
width=${BACKBONE_WIDTH:-64}
ab_options=${ABLATION_OPTIONS---output-head displacements --elbo-weight 1 --optimizer adam --lr 5e-4}
threads=()
[[ -n "${THREADS:-}" ]] && threads=(--threads "$THREADS")
mkdir -p "$work/eval" "$work/runs"
bench=$work/bench
ks=1,5,10,20,50,100,200
stamp() { date +%s; }
t0=$(stamp)
[[ -f "$bench/test/dataset.json" ]] || scripts/make-sumo-benchmark.sh "$bench" >"$work/bench.log" 2>&1
t1=$(stamp)

train() {  # train NAME ARGS...: a resumable run into runs/NAME.mmst; skipped when finished
  local name=$1; shift
  "$mmst" train --data "$bench/train" --val "$bench/val" --preset cpu --seed 1 --out "$work/runs/$name.mmst" \
    --resume "${threads[@]}" "$@" >"$work/runs/$name.log" 2>"$work/runs/$name.err"
}
evaluate() {  # evaluate NAME CHECKPOINT [ARGS...]
  local name=$1 model=$2; shift 2
  [[ -f "$work/eval/$name.json" && "$work/eval/$name.json" -nt "$model" ]] && return
  "$mmst" eval --model "$model" --data "$bench/test" --k "$ks" --seed 7 --json "$work/eval/$name.json" "${threads[@]}" "$@" \
    >/dev/null 2>"$work/eval/$name.err"
}

# MMST, the paper's model.
model=${MODEL:-}
if [[ -z "$model" ]]; then
  train mmst --epochs "$epochs"
  model="$work/runs/mmst.mmst"
fi
t2=$(stamp)
"$mmst" info --model "$model" >"$work/model-info.txt"
evaluate mmst "$model"
for b in cv oracle; do
  [[ -f "$work/eval/$b.json" ]] || "$mmst" eval --baseline "$b" --data "$bench/test" --k "$ks" --json "$work/eval/$b.json" \
    >/dev/null 2>&1
done
# Figures 3 and 4: k from 2^4 to 2^13, on the first 500 test samples.
[[ -f "$work/eval/mmst-large-k.json" && "$work/eval/mmst-large-k.json" -nt "$model" ]] ||
  "$mmst" eval --model "$model" --data "$bench/test" --k 16,32,64,128,256,512,1024,2048,4096,8192 --seed 7 \
    --max-samples 500 --json "$work/eval/mmst-large-k.json" >/dev/null 2>&1
t3=$(stamp)

# Table I (MoN n) and Table II (distance), shorter schedules.
read -r -a ab_shared <<<"$ab_options"
short=(--epochs "$ab_epochs" --max-steps "$ab_steps" "${ab_shared[@]}")
for n in 16 32 64 128 256; do
  train "n$n" "${short[@]}" --n "$n"
  evaluate "n$n" "$work/runs/n$n.mmst"
done
for d in l1 mix; do
  train "$d" "${short[@]}" --distance "$d"
  evaluate "$d" "$work/runs/$d.mmst"
done
t4=$(stamp)

# The learned baselines: same data and rasters, Adam, from scratch.
bl=(--epochs "$bl_epochs" --max-steps "$bl_steps" --optimizer adam --lr 5e-4 --backbone "$backbone"
    --backbone-width "$width" --hidden 4096)
for m in 5 16; do
  train "mtp$m" "${bl[@]}" --kind mtp --modes "$m"
  evaluate "mtp$m" "$work/runs/mtp$m.mmst"
done
for e in 2 4 8; do
  train "covernet$e" "${bl[@]}" --kind covernet --epsilon "$e"
  evaluate "covernet$e" "$work/runs/covernet$e.mmst"
done
t5=$(stamp)

cat >"$work/timing.json" <<JSON
{"benchmark_s": $((t1 - t0)), "training_s": $((t2 - t1)), "evaluation_s": $((t3 - t2)),
 "ablations_s": $((t4 - t3)), "baselines_s": $((t5 - t4)), "total_s": $((t5 - t0)),
 "machine": "$(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo), $(lscpu | sed -n 's/^Model name: *//p' | head -1)",
 "date": "$(date -u +%Y-%m-%d)", "model": "$model", "epochs": $epochs,
 "ablation_epochs": $ab_epochs, "ablation_steps": $ab_steps, "baseline_epochs": $bl_epochs,
 "baseline_steps": $bl_steps, "backbone": "$backbone", "backbone_width": $width,
 "ablation_options": "$ab_options"}
JSON
# The shipped model's section (scripts/results_shipped.py) is kept across a rewrite.
previous=$(mktemp)
cp docs/RESULTS.md "$previous" 2>/dev/null || true
/usr/bin/python3 scripts/results_report.py "$work" docs >docs/RESULTS.md
/usr/bin/python3 scripts/results_shipped.py --carry "$previous" docs/RESULTS.md
rm -f "$previous"
echo "wrote docs/RESULTS.md and docs/figures/ ($((t5 - t0)) s)"
