#!/usr/bin/env bash
# A calibration split with main streets (docs/DIAGNOSIS.md, "Calibrating on every window", finding 59).
# The arms of sidewalks-experiment.sh that were trained with main-street towns (walk-main) are ranked by
# a calibration split that has none: the calib towns rebuilt with a sidewalk on every road. A calibration
# split must let its vehicles do what the model's training data does (finding 42), so here it also
# holds two more main-street towns (sumo_lib.sh main_street_town; seeds, lattices and trips of no other
# town), built and rebuilt with sidewalks as the training data's were, simulated as a held-out split is.
# Each arm of WALK_DIR (walk-sSEED, walk-main-sSEED of SEEDS) is calibrated on it (`mmst calibrate`: the
# spread on the windows that move, the temperature on every window, --temperature-data), and its
# minFDE_6 on the split at its fitted spread printed (the ranking), then scored as served on Berlin, its
# windows that move and every window (to report, not to rank). No training.
# Usage: scripts/main-calib-experiment.sh BENCH_DIR WALK_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (its test split); WALK_DIR: sidewalks-experiment.sh output
#   with MAIN_DIR (its calib-walk split, its ARM.mmst arms). Env: SEEDS (10 11), THREADS (2), MMST (build/bin/mmst).
# Writes OUT_DIR/sumo (the two towns), OUT_DIR/calib-main(-all) (the split: the windows that move, every
# window), OUT_DIR/ARM-ct.mmst, OUT_DIR/scores/*.json(l) and OUT_DIR/report.md. Every stage resumes when rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: main-calib-experiment.sh BENCH_DIR WALK_DIR OUT_DIR"
bench=${1:?$usage} walk=${2:?$usage} out=${3:?$usage}
mmst=${MMST:-build/bin/mmst} threads=${THREADS:-2}
read -r -a seeds <<<"${SEEDS:-10 11}"
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools sim_s=600
mkdir -p "$out/sumo" "$out/scores"
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
allow_turnarounds  # as the calib towns with turnarounds and the training data are built

if [[ ! -f "$out/sumo/main-c2.fcd.xml.gz" ]]; then
  main_street_town main-c1-built 97 13 13 50
  main_street_town main-c2-built 98 14 12 45
  for name in main-c1 main-c2; do with_sidewalks "$out/sumo/$name-built.net.xml" "$out/sumo/$name.net.xml"; done
  simulate main-c1 "$out/sumo/main-c1.net.xml" 204 1.5 &
  simulate main-c2 "$out/sumo/main-c2.net.xml" 205 1.5 &
  wait
fi
# shellcheck disable=SC2046  # pairs' words
dataset_again "$mmst" "$walk/calib-walk" "$out/calib-main" 0.5 $(pairs main-c1 main-c2)
# shellcheck disable=SC2046
dataset_again "$mmst" "$walk/calib-walk" "$out/calib-main-all" 0 $(pairs main-c1 main-c2)
arms=()
for seed in "${seeds[@]}"; do arms+=("walk-s$seed" "walk-main-s$seed"); done
for arm in "${arms[@]}"; do
  calibrate_once "$mmst" "$threads" "$out" "$arm-ct" "$walk/$arm.mmst" "$out/calib-main" \
    --temperature-data "$out/calib-main-all"
done
dataset_again "$mmst" "$bench/test" "$out/test-all" 0
for arm in "${arms[@]}"; do
  served_score "$mmst" "$threads" "$out/scores/test-$arm" "$out/$arm-ct.mmst" "$bench/test"
  served_score "$mmst" "$threads" "$out/scores/test-all-$arm" "$out/$arm-ct.mmst" "$out/test-all"
done
for split in test:"$bench/test" test-all:"$out/test-all"; do
  [[ -f "$out/scores/${split%%:*}-cv.json" ]] || "$mmst" eval --data "${split#*:}" --baseline cv --k 1 --max-samples 0 \
    --json "$out/scores/${split%%:*}-cv.json" >/dev/null 2>&1
done
ranking() {  # each arm's fitted spread and temperature and its minFDE_6 on the split at that spread (calibrate's report)
  local arm s t fde
  echo "The calibration split with main streets (\`$out/calib-main\`: \`$walk/calib-walk\` and two main-street towns):"
  echo "each arm's spread (the least minFDE_6 on its windows that move) and temperature (on every window, \`$out/calib-main-all\`)."
  echo
  echo "| arm | s, T | calibration split minFDE_6 at s |"
  echo "|---|---|---|"
  for arm in "${arms[@]}"; do
    s=$(sed -n 's/^mode_latent_scale \([0-9.]*\):.*/\1/p' "$out/$arm-ct.calibrate.txt")
    fde=$(sed -n 's/^mode_latent_scale .* -> \([0-9.]*\)$/\1/p' "$out/$arm-ct.calibrate.txt")
    t=$(sed -n 's/^mode_temperature \([0-9.]*\):.*/\1/p' "$out/$arm-ct.calibrate.txt")
    echo "| $arm | $s, $t | $fde |"
  done
  echo
}
{
  ranking
  /usr/bin/python3 scripts/arms_report.py --scores "$out/scores" --reference "walk-s${seeds[-1]}" \
    --intro "Scored as served (on-road preference 4, seed 7, fp32 generator; modes: six of 200 draws; paired: the mean \
per-window difference in minFDE_6 from walk-s${seeds[-1]}, with its standard error)." \
    --machine "$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)" \
    --split "test=Berlin (test), the windows that move" --split "test-all=Berlin (test), every window" "${arms[@]}"
} >"$out/report.md"
cat "$out/report.md"
