#!/usr/bin/env bash
# Main streets in the training data (docs/DIAGNOSIS.md, "Main streets and sidewalks"): on Berlin
# the model's draws travel less far than its cars do, most of all on its single-lane 50 km/h streets, where
# cars keep their speed past junction after junction of side streets that give way to them. In the
# generated towns a single-lane road is a side street: slower, crossing other side streets as an
# equal, its cars turning and yielding. Three procedural towns of main streets (sumo_lib.sh
# main_street_town), each simulated with eight seeds, are added to the training set of
# close-junctions-experiment.sh's `close` arms (CLOSE_DIR/close-train); the model those were trained
# from is trained on it from the same start, schedule and steps as close-junctions-experiment.sh's `close` arms (`main`, each seed of SEEDS),
# each calibrated on the calib towns built with turnarounds and scored as served on the held-out
# splits, a fourth main-street town (main-v, held out) among them, with per-window differences
# paired against `close` of the same seed. No real-world network goes into training.
# Usage: scripts/main-streets-experiment.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; PRIO_DIR: priority-junctions-experiment.sh output
#   (its calib-turnarounds and turnarounds-val splits); CLOSE_DIR: close-junctions-experiment.sh output (its
#   close-train, close-val, its close-sSEED arms and their scores, copied in, are not trained or scored again).
#   Env: BASE (model/weights/mmst-cpu-2026-12-25.mmst, the close arms' start), SEEDS (10 11), EPOCHS (3) x STEPS
#   (2000), LR (1.5e-4), THREADS (2), MMST (build/bin/mmst); DATA_ONLY=1 builds the towns and datasets and stops.
#   Every stage resumes from what it wrote when rerun.
# Writes OUT_DIR/sumo (the towns), OUT_DIR/main-train, OUT_DIR/main-val, OUT_DIR/main-sSEED.mmst (+ -ct.mmst,
# calibrated), OUT_DIR/scores/*.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: main-streets-experiment.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR"
bench=${1:?$usage} prio=${2:?$usage} close=${3:?$usage} out=${4:?$usage}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu-2026-12-25.mmst} threads=${THREADS:-2}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools sim_s=1200
mkdir -p "$out/sumo" "$out/scores"
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
allow_turnarounds  # as the training set's networks are built

town_seeds=${TOWN_SEEDS:-101 102 103 104 105 106 107 108}
towns() {  # three training towns and a held-out one (town_splits simulates them)
  main_street_town main-1 91 14 12 50
  main_street_town main-2 92 12 14 45
  main_street_town main-3 93 15 11 55
  main_street_town main-v 94 13 12 50
}
town_splits "$mmst" main "$close/close-train"
[[ -n "${DATA_ONLY:-}" ]] && exit 0

read -ra seeds <<<"${SEEDS:-10 11}"
arms=()
for seed in "${seeds[@]}"; do
  copy_arm "$close" "$out" "close-s$seed"  # the control: close-junctions-experiment.sh's arm
  EPOCHS=${EPOCHS:-3} SEED=$seed train_calibrated "$mmst" "$threads" "$out" "main-s$seed" "$out/main-train" "$base" \
    "$bench/val" "$prio/calib-turnarounds/data"
  arms+=("close-s$seed" "main-s$seed")
done
copy_base_scores "$close" "$out"
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$base" "${arms[@]}"
score_split "$mmst" "$threads" "$out" close "$close/close-val" "$base" "${arms[@]}"
score_split "$mmst" "$threads" "$out" main "$out/main-val" "$base" "${arms[@]}"
pairs=()
for seed in "${seeds[@]}"; do pairs+=(--pair "main-s$seed=close-s$seed"); done
held_out_report "$out" "\`$base\` (base) trained on with three towns of close junctions (close: close-s10 was shipped on \
the morning of 2026-12-25) or with three towns of main streets as well (main), each seed of each at its own fitted spread and \
temperature; scored as served (on-road preference 4, seed 7, fp32 generator; modes: six of 200 draws; paired: the mean \
per-window difference in minFDE_6, with its standard error)." "${held_out_splits[@]}" "${close_split[@]}" \
  --split "main=held-out main-street town" "${berlin_split[@]}" "${pairs[@]}" base "${arms[@]}"
