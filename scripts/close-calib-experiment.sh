#!/usr/bin/env bash
# A calibration split with close junctions (docs/DIAGNOSIS.md, "Calibrating where junctions are close"):
# the modes' spread s and temperature T are fitted where the cars do what the model is scored on. The
# calib towns built with turnarounds (PRIO_DIR/calib-turnarounds, where the shipped model's s and T
# were fitted) and two more procedural towns of close junctions (sumo_lib.sh close_town; seeds, lattices
# and trips none of the training or held-out towns has), as a held-out split is built (every 5 s of a
# track, the windows that move); MODEL calibrated on it (`mmst calibrate`, its defaults), then scored
# as served against MODEL as it is (base) on the held-out splits, the held-out close town and Berlin,
# with paired per-window differences (runs_lib.sh, arms_report.py). No training.
# Usage: scripts/close-calib-experiment.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR [MODEL]
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; PRIO_DIR: priority-junctions-experiment.sh output;
#   CLOSE_DIR: close-junctions-experiment.sh output (its close-val, the held-out close town).
#   MODEL: default model/weights/mmst-cpu.mmst. Env: THREADS (2), MMST (build/bin/mmst).
# Writes OUT_DIR/sumo (the two towns), OUT_DIR/calib-close (the split), OUT_DIR/close-calib-ct.mmst,
# OUT_DIR/scores/*.json(l) and OUT_DIR/report.md. Every stage resumes from what it wrote when rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: close-calib-experiment.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR [MODEL]"
bench=${1:?$usage} prio=${2:?$usage} close=${3:?$usage} out=${4:?$usage}
model=${5:-model/weights/mmst-cpu.mmst}
mmst=${MMST:-build/bin/mmst} threads=${THREADS:-2}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools sim_s=600
mkdir -p "$out/sumo" "$out/scores"
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
allow_turnarounds  # as the calib towns with turnarounds and the training data are built

if [[ ! -f "$out/sumo/close-c2.fcd.xml.gz" ]]; then
  close_town close-c1 85 14 11 55
  close_town close-c2 86 12 13 50
  simulate close-c1 "$out/sumo/close-c1.net.xml" 202 1.5 &
  simulate close-c2 "$out/sumo/close-c2.net.xml" 203 1.5 &
  wait
fi
if [[ ! -f "$out/calib-close/dataset.json" ]]; then
  ct=$prio/calib-turnarounds/sumo
  # shellcheck disable=SC2046  # pairs' words
  "$mmst" data sumo --net "$ct/town-v1.net.xml" --fcd "$ct/town-v1.fcd.xml.gz" \
    --net "$ct/town-v2.net.xml" --fcd "$ct/town-v2.fcd.xml.gz" \
    $(pairs close-c1 close-c2) --stride-steps 10 --min-travel 0.5 --out "$out/calib-close" >"$out/calib-close.txt"
fi
calibrate_once "$mmst" "$threads" "$out" close-calib-ct "$model" "$out/calib-close"
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$model" close-calib
score_split "$mmst" "$threads" "$out" close "$close/close-val" "$model" close-calib
held_out_report "$out" "\`$model\` as it is (base: its spread and temperature fitted on the calib towns built with turnarounds) \
and the same weights calibrated on those towns with two towns of close junctions (close-calib: \`$out/calib-close\`); \
scored as served (on-road preference 4, seed 7, fp32 generator; modes: six of 200 draws; paired: the mean per-window \
difference in minFDE_6 from base, with its standard error)." \
  "${held_out_splits[@]}" "${close_split[@]}" "${berlin_split[@]}" base close-calib
