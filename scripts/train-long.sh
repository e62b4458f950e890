#!/usr/bin/env bash
# The shipped model trained on, long (docs/DIAGNOSIS.md, "Training long on close junctions"): its own
# training state (BASE.state: Adam's moments, the step count, the epochs done) resumed on DATA with
# `mmst train --resume --epochs EPOCHS`, the cosine schedule stretched over EPOCHS (the epochs BASE's
# log holds count among them), checkpointed every epoch: a stopped run goes on from its last epoch when
# the script is run again, in this session or the next. Then, once every epoch is done, calibrated on
# the calib towns built with turnarounds and scored as served on the held-out splits and Berlin
# against BASE, with paired per-window differences (runs_lib.sh, arms_report.py); so is the average
# of BASE and the run (WISE: the run's share, 0.5).
# Usage: scripts/train-long.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (validation, calib, Berlin); PRIO_DIR:
#   priority-junctions-experiment.sh output (calib-turnarounds, turnarounds-val); CLOSE_DIR:
#   close-junctions-experiment.sh output (close-train, the shipped model's data; close-val).
#   Env: EPOCHS (15), BASE (model/weights/mmst-cpu.mmst, with its .state and .log.jsonl), WISE (0.5), EVERY (a Berlin split of every window: scored too), THREADS (2),
#   MMST (build/bin/mmst).
# Writes OUT_DIR/long.mmst (+ .state, .log.jsonl: the run), OUT_DIR/wise.mmst, OUT_DIR/{long,wise}-ct.mmst (calibrated),
# OUT_DIR/scores/*.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: train-long.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR"
bench=${1:?$usage} prio=${2:?$usage} close=${3:?$usage} out=${4:?$usage}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu.mmst} threads=${THREADS:-2} epochs=${EPOCHS:-15}
mkdir -p "$out/scores"
every=()
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
if [[ ! -f "$out/long.mmst.state" ]]; then
  [[ -f "$base.state" && -f "$base.log.jsonl" ]] || { echo "train-long.sh: $base has no .state and .log.jsonl to resume" >&2; exit 2; }
  cp "$base" "$out/long.mmst"
  cp "$base.state" "$out/long.mmst.state"
  cp "$base.log.jsonl" "$out/long.mmst.log.jsonl"
fi
if [[ $(wc -l <"$out/long.mmst.log.jsonl") -lt $epochs ]]; then
  "$mmst" train --data "$close/close-train" --val "$bench/val" --resume --epochs "$epochs" --threads "$threads" \
    --loader-threads 1 --out "$out/long.mmst" >>"$out/train.txt" 2>>"$out/train.err"
fi
# And halfway between BASE and the run, weight by weight (`mmst average`, WiSE-FT's interpolation at its
# paper's default share): training on moves the model towards the generated towns; the average keeps
# half of where it started.
[[ -f "$out/wise.mmst" ]] || "$mmst" average --model "$base" --with "$out/long.mmst" --weight "${WISE:-0.5}" \
  --out "$out/wise.mmst" >/dev/null
for arm in long wise; do calibrate_once "$mmst" "$threads" "$out" "$arm-ct" "$out/$arm.mmst" "$prio/calib-turnarounds/data"; done
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$base" long wise
score_split "$mmst" "$threads" "$out" close "$close/close-val" "$base" long wise
if [[ -n "${EVERY:-}" ]]; then  # Berlin with every window kept (dense-traffic-experiment.sh's bench/test)
  score_split "$mmst" "$threads" "$out" every "$EVERY" "$base" long wise
  every=(--split "every=Berlin, every window")
fi
held_out_report "$out" "\`$base\` (base), the same trained on from its own state to $epochs epochs of its data (long) \
and the weights halfway between the two (wise: \`mmst average --weight ${WISE:-0.5}\`), each calibrated alike; scored as \
served (on-road preference 4, seed 7, fp32 generator; modes: six of 200 draws; paired: the mean per-window difference in \
minFDE_6 from base, with its standard error)." \
  "${held_out_splits[@]}" "${close_split[@]}" "${berlin_split[@]}" "${every[@]}" base long wise
