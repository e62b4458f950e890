#!/usr/bin/env bash
# Does a heavier minimum-over-N term spread the draws over more of the futures (docs/DIAGNOSIS.md,
# "The MoN weight")? The six modes are clustered from the draws, and on Berlin the draws are
# narrower than the futures (findings 31, 38); the MoN term (eq. 4, best of n = 32 draws) is what
# rewards covering them, beside the ELBO's reconstruction. A controlled pair from the same start
# (BASE, the shipped model), on the same data (DATA, the shipped model's: train-turnarounds.sh's
# dense-turnarounds-train), seed, schedule and steps: `again` (the shipped recipe: MoN weight 1),
# `mon-2` and `mon-4` (MoN weight 2 and 4); each calibrated on the calib towns built with
# turnarounds and scored as served on the held-out splits, with paired per-window differences from
# BASE and from `again`.
# No real-world network goes into training.
# Usage: scripts/mon-weight-experiment.sh BENCH_DIR PRIO_DIR DATA_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; PRIO_DIR: priority-junctions-experiment.sh output
#   (its calib-turnarounds and turnarounds-val splits); DATA_DIR: the training dataset.
#   Env: BASE (model/weights/mmst-cpu.mmst), ARMS (again mon-2 mon-4), EPOCHS (3) x STEPS (2000: about 4
#   minutes an epoch at 2 threads here), LR (1.5e-4), SEED (10), THREADS (2), MMST (build/bin/mmst).
#   Every stage resumes from what it wrote when rerun (training from its last epoch).
# Writes OUT_DIR/ARM.mmst (+ .log.jsonl, .state), OUT_DIR/ARM-ct.mmst (calibrated), OUT_DIR/scores/*.json(l)
# and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: mon-weight-experiment.sh BENCH_DIR PRIO_DIR DATA_DIR OUT_DIR"
bench=${1:?$usage} prio=${2:?$usage} data=${3:?$usage} out=${4:?$usage}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu.mmst} threads=${THREADS:-2}
mkdir -p "$out/scores"
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
declare -A flags=([again]="--beta 1" [mon-2]="--beta 2" [mon-4]="--beta 4")
read -ra arms <<<"${ARMS:-again mon-2 mon-4}"
for arm in "${arms[@]}"; do
  [[ -n "${flags[$arm]+x}" ]] || { echo "mon-weight-experiment.sh: unknown arm '$arm' (known: ${!flags[*]})" >&2; exit 2; }
done
for arm in "${arms[@]}"; do
  # shellcheck disable=SC2086  # the arm's flags are words
  EPOCHS=${EPOCHS:-3} SEED=${SEED:-10} train_calibrated "$mmst" "$threads" "$out" "$arm" "$data" "$base" "$bench/val" \
    "$prio/calib-turnarounds/data" ${flags[$arm]}
done
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$base" "${arms[@]}"
pairs=()
for arm in "${arms[@]}"; do [[ "$arm" != again && " ${arms[*]} " == *" again "* ]] && pairs+=(--pair "$arm=again"); done
held_out_report "$out" "\`$base\` (base) and the same trained further on its own data with the MoN weight 1 (again), 2 \
(mon-2) and 4 (mon-4), each at its own fitted spread and temperature; scored as served (on-road preference 4, seed 7, \
fp32 generator; modes: six of 200 draws; paired: the mean per-window difference in minFDE_6 from base, with its \
standard error)." "${held_out_splits[@]}" "${berlin_split[@]}" "${pairs[@]}" base "${arms[@]}"
