#!/usr/bin/env bash
# Priority junctions and U-turns in the training data (docs/DIAGNOSIS.md, "Where Berlin's error
# lies"): most junctions of a real city are unsignalised priority junctions, and its vehicles turn
# around at them; the generated training networks' junctions are mostly traffic lights and stops,
# and they are built without turnarounds (--no-turnarounds), so no training vehicle turns around.
# Three procedural towns whose junctions are mostly priority ones (scripts/gen_city_net.py
# --junction-weights) are built twice, without turnarounds (arm `priority`) and with them (arm
# `turnarounds`: the same towns, SUMO's default), simulated (four seeds each) and added to the mixed training data;
# the shipped model is fine-tuned on each and, for control, on the mixed data alone: the same steps,
# seed, schedule and start. A fourth arm (`all-turnarounds`, LONG_EPOCHS x LONG_STEPS) also rebuilds
# the benchmark's 19 training networks with turnarounds and simulates their free traffic again, so
# that every free-traffic window may turn around. Each is calibrated on the calib split and scored
# as served on the calib towns, a fourth held-out priority town of each build (pval, uval) and the
# Berlin test split; the shipped model and the all-turnarounds arm also calibrated on the calib towns
# rebuilt with turnarounds (`-ct`, scored on them too: ctval).
# No real-world network goes into training.
# Usage: scripts/priority-junctions-experiment.sh BENCH_DIR DENSE_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; DENSE_DIR: dense-traffic-experiment.sh output.
#   Env: BASE (model/weights/mmst-cpu-2026-12-24.mmst: the model its arms started from), EPOCHS (4) x STEPS (500), LONG_EPOCHS (4) x LONG_STEPS (2000),
#   LR (1.5e-4, cosine), WEIGHTS
#   (0.08,0.72,0.15,0.05: traffic light, priority, right-before-left, all-way stop), THREADS (2),
#   MMST (build/bin/mmst); DATA_ONLY=1 builds only what the long arm is trained, calibrated and
#   scored on (the towns, free-turnarounds, all-turnarounds-train, the held-out splits,
#   calib-turnarounds) and stops. Every stage resumes from what it wrote when rerun.
# Writes OUT_DIR/sumo (the towns), OUT_DIR/free-turnarounds, OUT_DIR/ARM-train, OUT_DIR/{priority,turnarounds}-val,
# OUT_DIR/ARM.mmst, OUT_DIR/scores/*.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: priority-junctions-experiment.sh BENCH_DIR DENSE_DIR OUT_DIR}
dense=${2:?usage: priority-junctions-experiment.sh BENCH_DIR DENSE_DIR OUT_DIR}
out=${3:?usage: priority-junctions-experiment.sh BENCH_DIR DENSE_DIR OUT_DIR}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu-2026-12-24.mmst} threads=${THREADS:-2}
weights=${WEIGHTS:-0.08,0.72,0.15,0.05}  # priority_town's (sumo_lib.sh)
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools sim_s=1200
mkdir -p "$out/sumo" "$out/scores"
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh

towns() {  # towns PREFIX: build PREFIX1-3 (training) and PREFIXv (held out), simulate them, two at a time
  priority_town "${1}1" 71 9 7 80
  priority_town "${1}2" 72 8 8 90
  priority_town "${1}3" 73 10 6 75
  priority_town "${1}v" 74 8 7 85
  simulate_seeds "${1}1" "${1}2" "${1}3"
  simulate "${1}v" "$out/sumo/${1}v.net.xml" 201 1.5 600
}
[[ -f "$out/sumo/town-pv.fcd.xml.gz" ]] || towns town-p
[[ -f "$out/sumo/town-uv.fcd.xml.gz" ]] || (allow_turnarounds; towns town-u)
# The long arm: the benchmark's 19 training networks rebuilt with turnarounds (the same seeds and
# demand), their free traffic simulated again.
free_turnarounds() {  # sumo_lib.sh builds into $out/sumo: here, OUT_DIR/free-turnarounds/sumo
  local out=$out/free-turnarounds
  allow_turnarounds
  mkdir -p "$out/sumo"
  training_networks
  simulate_training "$sim_s"
  touch "$out/done"
}
[[ -f "$out/free-turnarounds/done" ]] || (free_turnarounds)
mixed_train_args "$bench" "$dense"
build() {  # build NAME ARGS...: a dataset of every window (as the mixed data), once
  [[ -f "$out/$1/dataset.json" ]] && return
  local name=$1; shift
  "$mmst" data sumo "$@" --stride-steps 6 --min-travel 0 --out "$out/$name" >"$out/$name.txt"
}
town_pairs() { seeds_pairs "${1}1" "${1}2" "${1}3"; }  # town_pairs PREFIX: every simulation of the three training towns
if [[ -z "${DATA_ONLY:-}" ]]; then
  build control-train "${args[@]}"
  # shellcheck disable=SC2046
  build priority-train "${args[@]}" $(town_pairs town-p)
  # shellcheck disable=SC2046
  build turnarounds-train "${args[@]}" $(town_pairs town-u)
fi
mixed_train_args "$bench" "$dense" "$out/free-turnarounds"
# shellcheck disable=SC2046
build all-turnarounds-train "${args[@]}" $(town_pairs town-u)
held_out() {  # held_out DIR NAME...: a split of the windows that move (as the benchmark's val, calib, test), once
  [[ -f "$1/dataset.json" ]] && return
  local dir=$1; shift
  # shellcheck disable=SC2046
  "$mmst" data sumo $(pairs "$@") --stride-steps 10 --min-travel 0.5 --out "$dir" >"$dir.txt"
}
held_out "$out/priority-val" town-pv
held_out "$out/turnarounds-val" town-uv

# The calib towns rebuilt with turnarounds (the same seeds and demand): a calibration split built as
# the all-turnarounds arm's training data is (the benchmark's calib towns have none). The shipped
# model and that arm calibrated on it (`-ct`), spread and temperature alike.
calib_turnarounds() {
  local out=$out/calib-turnarounds
  allow_turnarounds
  mkdir -p "$out/sumo"
  calib_networks
  sim_s=600 simulate_calib
  held_out "$out/data" town-v1 town-v2
}
[[ -f "$out/calib-turnarounds/data/dataset.json" ]] || (calib_turnarounds)
[[ -n "${DATA_ONLY:-}" ]] && exit 0

calibrate() { calibrate_once "$mmst" "$threads" "$out" "$@"; }  # calibrate NAME MODEL DATA: OUT_DIR/NAME.mmst, once
for arm in control priority turnarounds all-turnarounds; do
  epochs=${EPOCHS:-4} steps=${STEPS:-500}
  [[ $arm == all-turnarounds ]] && epochs=${LONG_EPOCHS:-4} steps=${LONG_STEPS:-2000}
  "$mmst" train --data "$out/$arm-train" --val "$bench/val" --init-from "$base" --optimizer adam --lr "${LR:-1.5e-4}" \
    --lr-schedule cosine --elbo-weight 1 --offroad-weight 2 --epochs "$epochs" --max-steps "$steps" --seed 8 \
    --threads "$threads" --loader-threads 1 --resume --out "$out/$arm.mmst" >"$out/$arm.train.txt" 2>"$out/$arm.train.err"
  calibrate "$arm" "$out/$arm.mmst" "$bench/calib"
done

calibrate base-ct "$base" "$out/calib-turnarounds/data"
calibrate all-turnarounds-ct "$out/all-turnarounds.mmst" "$out/calib-turnarounds/data"

score() {  # score NAME MODEL DATA: samples and six modes as served (on-road preference 4), seed 7, fp32 generator
  local s=$out/scores/$1
  # A calibration moves the modes only (samples are drawn from the prior): a -ct arm's samples are its model's.
  [[ $1 == *-ct && -f "${s%-ct}-samples.json" ]] && cp "${s%-ct}-samples.json" "$s-samples.json"
  served_score "$mmst" "$threads" "$s" "$2" "$3"
}
for split in calib:"$bench/calib" ctval:"$out/calib-turnarounds/data" pval:"$out/priority-val" uval:"$out/turnarounds-val" \
  test:"$bench/test"; do
  for arm in base:"$base" control:"$out/control.mmst" priority:"$out/priority.mmst" turnarounds:"$out/turnarounds.mmst" \
    all-turnarounds:"$out/all-turnarounds.mmst" base-ct:"$out/base-ct.mmst" all-turnarounds-ct:"$out/all-turnarounds-ct.mmst"; do
    [[ ${split%%:*} == ctval && ${arm%%:*} != base* && ${arm%%:*} != all-* ]] && continue  # its split: the two pairs only
    score "${split%%:*}-${arm%%:*}" "${arm#*:}" "${split#*:}"
  done
  [[ -f "$out/scores/${split%%:*}-cv.json" ]] || "$mmst" eval --data "${split#*:}" --baseline cv --k 1 --max-samples 0 \
    --json "$out/scores/${split%%:*}-cv.json" >/dev/null 2>&1
done
/usr/bin/python3 - "$out" "$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)" \
  >"$out/report.md" <<'PY'
import sys
from pathlib import Path
sys.path.insert(0, "scripts")
from report_lib import served_arms_table
out, machine = Path(sys.argv[1]), sys.argv[2]
print(f"Fine-tuned from the shipped model, the same seed and schedule (all-turnarounds: four times the steps); scored as served (on-road preference 4, seed 7, "
      f"fp32 generator; modes: six of 200 draws at each checkpoint's fitted spread and temperature); machine: {machine}.\n")
served_arms_table(out / "scores", (("calib", "calib (2 held-out towns)"), ("ctval", "calib towns built with turnarounds"),
                                    ("pval", "held-out priority town"), ("uval", "held-out priority town, turnarounds"),
                                    ("test", "Berlin (test)")),
                  ("base", "control", "priority", "turnarounds", "all-turnarounds", "base-ct", "all-turnarounds-ct"))
PY
cat "$out/report.md"
