#!/usr/bin/env bash
# The modes' temperature fitted on every window (docs/DIAGNOSIS.md, "Calibrating on every window"). A
# server is asked about standing cars as well as moving ones, but the calibration splits keep only the
# windows that move (as validation and the test split do: --min-travel 0.5). MODEL's calibration split
# (CALIB_DIR) is built again from its own inputs with every window kept (--min-travel 0: KEY-all), and
# MODEL calibrated two ways (`mmst calibrate`, its defaults otherwise): `every`, the spread and the
# temperature both fitted on every window; `t-every`, the spread fitted on the windows that move, as
# before, and the temperature at it on every window (--temperature-data). MODEL as it is (base) and both
# are scored as served on the calibration split, Berlin and each HELD_OUT split, each as built (the
# windows that move) and with every window kept, with per-window differences paired against base.
# No training.
# Usage: scripts/every-window-calib-experiment.sh BENCH_DIR CALIB_DIR OUT_DIR [MODEL]
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (its test split, Berlin); CALIB_DIR: the split MODEL's
#   spread and temperature were fitted on. MODEL: default model/weights/mmst-cpu.mmst.
#   Env: HELD_OUT ("KEY=DIR=TITLE;..." more held-out splits, none by default), ARMS ("t-every every": the
#   arms calibrated and scored), THREADS (2), MMST (build/bin/mmst).
# Writes OUT_DIR/KEY-all (each split with every window), OUT_DIR/every-ct.mmst and OUT_DIR/t-every-ct.mmst
# (MODEL calibrated), OUT_DIR/scores/*.json(l) and OUT_DIR/report.md. Every stage resumes from what it
# wrote when rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: every-window-calib-experiment.sh BENCH_DIR CALIB_DIR OUT_DIR [MODEL]"
bench=${1:?$usage} calib=${2:?$usage} out=${3:?$usage}
model=${4:-model/weights/mmst-cpu.mmst}
mmst=${MMST:-build/bin/mmst} threads=${THREADS:-2}
read -r -a arms <<<"${ARMS:-t-every every}"
mkdir -p "$out/scores"
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh

splits=("calib=$calib=calibration split" "test=$bench/test=Berlin (test)")
IFS=';' read -r -a more <<<"${HELD_OUT:-}"
splits+=("${more[@]}")
titles=()
for split in "${splits[@]}"; do
  IFS='=' read -r key dir title <<<"$split"
  dataset_again "$mmst" "$dir" "$out/$key-all" 0  # every window: none refused for standing
done
for arm in "${arms[@]}"; do
  case $arm in
    every) calibrate_once "$mmst" "$threads" "$out" every-ct "$model" "$out/calib-all" ;;
    t-every) calibrate_once "$mmst" "$threads" "$out" t-every-ct "$model" "$calib" --temperature-data "$out/calib-all" ;;
    *) echo "every-window-calib-experiment.sh: unknown arm '$arm' (known: t-every every)" >&2; exit 2 ;;
  esac
done
for split in "${splits[@]}"; do
  IFS='=' read -r key dir title <<<"$split"
  score_split "$mmst" "$threads" "$out" "$key" "$dir" "$model" "${arms[@]}"
  score_split "$mmst" "$threads" "$out" "$key-all" "$out/$key-all" "$model" "${arms[@]}"
  titles+=(--split "$key=$title, the windows that move" --split "$key-all=$title, every window")
done
held_out_report "$out" "\`$model\` as it is (base: its spread and temperature fitted on \`$calib\`, the windows that move), \
the same weights with the temperature fitted on every window of the same split at the same spread (t-every: \
\`$out/calib-all\`, --min-travel 0) and with both fitted there (every); scored as served (on-road preference 4, seed 7, \
fp32 generator; modes: six of 200 draws; paired: the mean per-window difference in minFDE_6 from base, with its \
standard error)." "${titles[@]}" base "${arms[@]}"
