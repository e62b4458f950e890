#!/usr/bin/env bash
# Sidewalks on every road of the training networks (docs/DIAGNOSIS.md, "Main streets and
# sidewalks"). netconvert's --sidewalks.guess adds a sidewalk to a road only up to
# --sidewalks.guess.max-speed (13.89 m/s by default), and the procedural towns' roads of 13.9, 16.7 and 19.4 m/s lie above it: in the training
# data a sidewalk means a road of 8.3 - 13.89 m/s, none a faster one, and the model reads a sidewalk
# as a slow road. A real city's 50 km/h streets have sidewalks (Berlin's: 618 of 691). Every network
# of the training set of close-junctions-experiment.sh's `close` arms (CLOSE_DIR/close-train; close-s10
# was shipped on the morning of 2026-12-25) is rebuilt from its own .net.xml with a
# sidewalk on every road up to MAX_SPEED (nothing else changes: the same roads, lanes between
# junctions, connections and turnarounds; no pedestrians are simulated, so the simulated tracks are
# kept), and the calib towns built with turnarounds alike; the model the close arms were trained from
# is trained on the rebuilt data from the same start, schedule and steps as close-junctions-experiment.sh's
# `close` arms (`walk`, each seed of SEEDS), calibrated on the rebuilt calib towns and scored as served
# on the held-out splits (as they were built, and the calib towns rebuilt), with per-window differences
# paired against `close` of the same seed. No real-world network goes into training.
# Usage: scripts/sidewalks-experiment.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; PRIO_DIR: priority-junctions-experiment.sh output
#   (its calib-turnarounds and turnarounds-val splits); CLOSE_DIR: close-junctions-experiment.sh output (its
#   close-train and close-val, its close-sSEED arms and their scores, copied in, are not trained or scored again).
#   Env: BASE (model/weights/mmst-cpu-2026-12-25.mmst, the close arms' start), MAX_SPEED (20 m/s: above every
#   generated road), SEEDS (10 11), EPOCHS (3) x STEPS (2000), LR (1.5e-4), THREADS (2), MMST (build/bin/mmst);
#   DATA_ONLY=1 builds the networks and datasets and stops; MAIN_DIR (main-streets-experiment.sh output) adds the
#   `walk-main` arms (MAIN_SEEDS, default SEEDS). Every stage resumes from what it wrote when rerun.
# Also a diagnostic split, Berlin's windows on its map with its sidewalks removed (scripts/strip_sidewalks.py).
# Writes OUT_DIR/nets (the rebuilt networks), OUT_DIR/walk-train, OUT_DIR/calib-walk, OUT_DIR/test-nowalk,
# OUT_DIR/walk-sSEED.mmst
# (+ -ct.mmst, calibrated), OUT_DIR/scores/*.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: sidewalks-experiment.sh BENCH_DIR PRIO_DIR CLOSE_DIR OUT_DIR"
bench=${1:?$usage} prio=${2:?$usage} close=${3:?$usage} out=${4:?$usage}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu-2026-12-25.mmst} threads=${THREADS:-2} max_speed=${MAX_SPEED:-20}
mkdir -p "$out/nets" "$out/scores"
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh  # with_sidewalks

without_sidewalks() {  # without_sidewalks NET OUT: NET's map with every sidewalk, walking area and crossing removed
  /usr/bin/python3 scripts/strip_sidewalks.py "$1" "$2" >/dev/null
}
build_rebuilt() {  # build_rebuilt DATASET_DIR OUT_DATASET REBUILD: OUT_DATASET from DATASET_DIR's tracks on its
  # networks rebuilt by REBUILD NET OUT (with_sidewalks or without_sidewalks), each into OUT_DIR/nets once (the
  # Nth input's as OUT_DATASET-N-NAME.net.xml)
  local words args=() i n=0 rebuilt
  mapfile -t words < <(dataset_args "$1")
  for ((i = 0; i < ${#words[@]}; i++)); do
    if [[ "${words[i]}" == --net ]]; then
      rebuilt=$out/nets/$(basename "$2")-$n-$(basename "${words[i + 1]}" .net.xml).net.xml
      [[ -f "$rebuilt" ]] || "$3" "${words[i + 1]}" "$rebuilt"
      args+=(--net "$rebuilt")
      ((++i, ++n))
    else
      args+=("${words[i]}")
    fi
  done
  "$mmst" data sumo "${args[@]}" --out "$2" >"$2.txt"
}
[[ -f "$out/walk-train/dataset.json" ]] || build_rebuilt "$close/close-train" "$out/walk-train" with_sidewalks
[[ -f "$out/calib-walk/dataset.json" ]] || build_rebuilt "$prio/calib-turnarounds/data" "$out/calib-walk" with_sidewalks
# A diagnostic split: Berlin's windows on its map without sidewalks (what the sidewalks tell a model).
[[ -f "$out/test-nowalk/dataset.json" ]] || build_rebuilt "$bench/test" "$out/test-nowalk" without_sidewalks
[[ -n "${DATA_ONLY:-}" ]] && exit 0

read -ra seeds <<<"${SEEDS:-10 11}"
arms=()
for seed in "${seeds[@]}"; do
  copy_arm "$close" "$out" "close-s$seed"  # the control: close-junctions-experiment.sh's arm
  EPOCHS=${EPOCHS:-3} SEED=$seed train_calibrated "$mmst" "$threads" "$out" "walk-s$seed" "$out/walk-train" "$base" \
    "$bench/val" "$out/calib-walk"
  arms+=("close-s$seed" "walk-s$seed")
done
# With MAIN_DIR (main-streets-experiment.sh output): its main-street towns rebuilt alike and added
# (`walk-main`, each seed of MAIN_SEEDS, paired against `walk` of the same seed), and its held-out
# main-street town rebuilt alike as a split.
pairs=()
for seed in "${seeds[@]}"; do pairs+=(--pair "walk-s$seed=close-s$seed"); done
main_splits=()
if [[ -n "${MAIN_DIR:-}" ]]; then
  [[ -f "$out/walk-main-train/dataset.json" ]] || build_rebuilt "$MAIN_DIR/main-train" "$out/walk-main-train" with_sidewalks
  [[ -f "$out/main-walk/dataset.json" ]] || build_rebuilt "$MAIN_DIR/main-val" "$out/main-walk" with_sidewalks
  read -ra main_seeds <<<"${MAIN_SEEDS:-${seeds[*]}}"
  for seed in "${main_seeds[@]}"; do
    EPOCHS=${EPOCHS:-3} SEED=$seed train_calibrated "$mmst" "$threads" "$out" "walk-main-s$seed" "$out/walk-main-train" \
      "$base" "$bench/val" "$out/calib-walk"
    arms+=("walk-main-s$seed")
    pairs+=(--pair "walk-main-s$seed=walk-s$seed")
  done
  main_splits=(--split "mainwalk=held-out main-street town, a sidewalk on every road")
fi
copy_base_scores "$close" "$out"
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$base" "${arms[@]}"
score_split "$mmst" "$threads" "$out" close "$close/close-val" "$base" "${arms[@]}"
score_split "$mmst" "$threads" "$out" ctwalk "$out/calib-walk" "$base" "${arms[@]}"
score_split "$mmst" "$threads" "$out" nowalk "$out/test-nowalk" "$base" "${arms[@]}"
[[ -z "${MAIN_DIR:-}" ]] || score_split "$mmst" "$threads" "$out" mainwalk "$out/main-walk" "$base" "${arms[@]}"
held_out_report "$out" "\`$base\` (base) trained on with three towns of close junctions (close: close-s10 was shipped on \
the morning of 2026-12-25) or on the same windows with every training network rebuilt with a sidewalk on every road (walk; \
walk-main: with main-streets-experiment.sh's towns rebuilt alike as well), each seed of each at its own fitted spread and \
temperature (walk's on the calib towns rebuilt alike); scored as served (on-road preference 4, seed 7, fp32 generator; \
modes: six of 200 draws; paired: the mean per-window difference in minFDE_6, with its standard error)." \
  "${held_out_splits[@]}" "${close_split[@]}" \
  --split "ctwalk=calib towns built with turnarounds, a sidewalk on every road" "${main_splits[@]}" "${berlin_split[@]}" \
  --split "nowalk=Berlin, its map without sidewalks (diagnostic)" "${pairs[@]}" base "${arms[@]}"
