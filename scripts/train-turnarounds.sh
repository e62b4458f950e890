#!/usr/bin/env bash
# Trains a model further on the turnaround data (docs/DIAGNOSIS.md, "Training on with
# turnarounds"): the mixed training data with every free-traffic network rebuilt with SUMO's default
# turnarounds and the priority-junction towns (scripts/priority-junctions-experiment.sh's
# `all-turnarounds` arm, BASE), then the same recipe again from that checkpoint (Adam, a half cosine
# from LR, the ELBO and off-road 2 terms, a new seed for a new order of the windows), the spread and
# temperature fitted on the calib towns built with turnarounds (arm `longer`). Arm
# `dense-turnarounds` (shipped): the same, but the dense traffic (more than half of those windows,
# simulated on the networks built without turnarounds) simulated again on the networks rebuilt with
# them, so that every training window may turn around; the same start, seed, steps and schedule.
# Arm `more-towns`: dense-turnarounds' data and three more priority-junction towns with turnarounds
# (seeds no other network has), each simulated four times. The model before and each arm are scored
# as served on the held-out splits: both builds of the calib towns, the held-out priority town with
# turnarounds and Berlin (with each window's lane, junction and turn).
# No real-world network goes into training.
# Usage: scripts/train-turnarounds.sh BENCH_DIR DENSE_DIR PRIO_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; DENSE_DIR: dense-traffic-experiment.sh output;
#   PRIO_DIR: priority-junctions-experiment.sh output (its data is built here when missing: DATA_ONLY=1).
#   Env: BASE (model/weights/mmst-cpu-2026-12-24-turnarounds.mmst: the all-turnarounds arm, calibrated),
#   ARMS (longer dense-turnarounds; also more-towns), EPOCHS (5) x STEPS
#   (2000: about 4 minutes an epoch at 2 threads here), LR (1.5e-4), SEED (9), THREADS (2),
#   MMST (build/bin/mmst).
#   Every stage resumes from what it wrote when rerun (training from its last epoch).
# Writes OUT_DIR/dense-turnarounds (its dense simulations), OUT_DIR/sumo (more-towns' towns), OUT_DIR/ARM-train,
# OUT_DIR/ARM.mmst (+ .log.jsonl, .state), OUT_DIR/ARM-ct.mmst (calibrated), OUT_DIR/scores/*.json(l)
# and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: train-turnarounds.sh BENCH_DIR DENSE_DIR PRIO_DIR OUT_DIR"
bench=${1:?$usage} dense=${2:?$usage} prio=${3:?$usage} out=${4:?$usage}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu-2026-12-24-turnarounds.mmst} threads=${THREADS:-2}
mkdir -p "$out/scores"
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools sim_s=1200
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh

DATA_ONLY=1 MMST=$mmst scripts/priority-junctions-experiment.sh "$bench" "$dense" "$prio"
read -ra arms <<<"${ARMS:-longer dense-turnarounds}"
for arm in "${arms[@]}"; do
  [[ " longer dense-turnarounds more-towns " == *" $arm "* ]] ||
    { echo "train-turnarounds.sh: unknown arm '$arm' (known: longer dense-turnarounds more-towns)" >&2; exit 2; }
done
data() {  # data ARM: its training dataset
  if [[ $1 == longer ]]; then echo "$prio/all-turnarounds-train"; else echo "$out/$1-train"; fi
}
inputs() {  # inputs DATASET [FOLDER]: the --net/--fcd arguments of DATASET's inputs (those whose network lies in FOLDER), a line each
  /usr/bin/python3 -c 'import json, sys
for i in json.load(open(sys.argv[1] + "/dataset.json"))["inputs"]:
    if i["net"].startswith(sys.argv[2]): print("--net\n%s\n--fcd\n%s" % (i["net"], i["fcd"]))' "$1" "${2:-}"
}
build() {  # build NAME ARGS...: OUT_DIR/NAME-train, every window (as the mixed data), once
  [[ -f "$out/$1-train/dataset.json" ]] && return
  local name=$1; shift
  rm -rf "$out/$name-train"
  "$mmst" data sumo "$@" --stride-steps 6 --min-travel 0 --out "$out/$name-train" >"$out/$name-train.txt"
}
if [[ " ${arms[*]} " == *" dense-turnarounds "* || " ${arms[*]} " == *" more-towns "* ]]; then
  [[ -f "$out/dense-turnarounds/bench/timing.txt" ]] || NET_DIR=$prio/free-turnarounds/sumo DATA_ONLY=1 MMST=$mmst \
    scripts/dense-traffic-experiment.sh "$bench" "$out/dense-turnarounds" >"$out/dense-turnarounds.txt"
  mixed_train_args "$bench" "$out/dense-turnarounds" "$prio/free-turnarounds"
  # The priority towns with turnarounds, as the long arm's data holds them.
  mapfile -t towns < <(inputs "$prio/all-turnarounds-train" "$(realpath "$prio")/sumo/")
  build dense-turnarounds "${args[@]}" "${towns[@]}"
fi
if [[ " ${arms[*]} " == *" more-towns "* ]]; then
  more_towns() {  # sumo_lib.sh builds into $out/sumo
    mkdir -p "$out/sumo"
    allow_turnarounds
    priority_town town-m1 75 9 8 80
    priority_town town-m2 76 8 7 95
    priority_town town-m3 77 10 7 70
    simulate_seeds town-m1 town-m2 town-m3
    touch "$out/sumo/done"
  }
  [[ -f "$out/sumo/done" ]] || (more_towns)
  mapfile -t more < <(inputs "$out/dense-turnarounds-train"; seeds_pairs town-m1 town-m2 town-m3)
  build more-towns "${more[@]}"
fi
for arm in "${arms[@]}"; do
  train_calibrated "$mmst" "$threads" "$out" "$arm" "$(data "$arm")" "$base" "$bench/val" "$prio/calib-turnarounds/data"
done
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$base" "${arms[@]}"
{
  /usr/bin/python3 - "$out" "$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)" <<'PY'
import sys
from pathlib import Path
sys.path.insert(0, "scripts")
from report_lib import paired_difference, served_arms_table
out, machine = Path(sys.argv[1]), sys.argv[2]
print(f"The shipped model (base) and the same trained further on the turnaround data (longer; dense-turnarounds: "
      f"its dense traffic on networks that turn around too), each at its own "
      f"fitted spread and temperature; scored as served (on-road preference 4, seed 7, fp32 generator; modes: six "
      f"of 200 draws; paired: the mean per-window difference in minFDE_6 from base, with its standard error); "
      f"machine: {machine}.\n")
served_arms_table(out / "scores", (("calib", "calib (2 held-out towns)"), ("ctval", "calib towns built with turnarounds"),
                                    ("uval", "held-out priority town, turnarounds"), ("test", "Berlin (test)")),
                  ("base", "longer", "dense-turnarounds", "more-towns"), reference="base")
for arm, reference in (("dense-turnarounds", "longer"), ("more-towns", "dense-turnarounds")):
    if all((out / "scores" / f"{split}-{a}-modes.jsonl").exists() for split in ("calib", "ctval", "uval", "test")
           for a in (arm, reference)):
        print(f"\n{arm} against {reference} (the same budget), paired minFDE_6: " + "; ".join(
            "%s %+.3f +- %.3f" % ((split,) + paired_difference(out / "scores" / f"{split}-{reference}-modes.jsonl",
                                                               out / "scores" / f"{split}-{arm}-modes.jsonl"))
            for split in ("calib", "ctval", "uval", "test")))
PY
  echo
  echo "Berlin, by the truth's turn and the junction ahead (error_decomposition_report.py), for each model."
  for arm in base "${arms[@]}"; do
    echo
    echo "### $arm"
    /usr/bin/python3 scripts/error_decomposition_report.py test "$bench/test" "$out/scores/test-$arm-modes.jsonl" \
      "$out/scores/test-cv.jsonl"
  done
} >"$out/report.md"
cat "$out/report.md"
