#!/usr/bin/env bash
# Close junctions in the training data (docs/DIAGNOSIS.md, "Where Berlin's modes end short"): a real
# city's road lanes run some 30 m from junction to junction, most of them small side-street
# junctions that main-road traffic passes at speed; the generated training networks' run 90 - 150 m,
# and on Berlin the model's modes end short of where its cars get to. Three procedural towns with
# junctions every few tens of metres (sumo_lib.sh close_town: 50 - 60 m lattices, mostly priority
# junctions, turnarounds allowed as in DATA), each simulated with eight seeds, are added to DATA (the
# shipped model's training set); the shipped model is trained on from the same start, schedule and
# steps on DATA alone (`again`) and on DATA with the towns (`close`), each with every seed of SEEDS
# (a trained arm's run-to-run spread is as large as the effects sought: finding 47); each calibrated
# on the calib towns built with turnarounds and scored as served on the held-out splits, a fourth
# close town (close-v, held out) among them, with paired per-window differences.
# No real-world network goes into training.
# Usage: scripts/close-junctions-experiment.sh BENCH_DIR PRIO_DIR DATA_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output; PRIO_DIR: priority-junctions-experiment.sh output
#   (its calib-turnarounds and turnarounds-val splits); DATA_DIR: the training dataset (train-turnarounds.sh's
#   dense-turnarounds-train). `again` is mon-weight-experiment.sh's arm of the same name (the same command):
#   its OUT_DIR/again.mmst, .state and .log.jsonl copied in as OUT_DIR/again-sSEED.* are not trained again.
#   Env: BASE (model/weights/mmst-cpu.mmst), ARMS (again close), SEEDS (10 11), EPOCHS (3) x STEPS (2000),
#   LR (1.5e-4), THREADS (2), MMST (build/bin/mmst); DATA_ONLY=1 builds the towns and datasets and stops.
#   Every stage resumes from what it wrote when rerun.
# Writes OUT_DIR/sumo (the towns), OUT_DIR/close-train, OUT_DIR/close-val, OUT_DIR/ARM-sSEED.mmst (+ -ct.mmst,
# calibrated), OUT_DIR/scores/*.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: close-junctions-experiment.sh BENCH_DIR PRIO_DIR DATA_DIR OUT_DIR"
bench=${1:?$usage} prio=${2:?$usage} data=${3:?$usage} out=${4:?$usage}
mmst=${MMST:-build/bin/mmst}
base=${BASE:-model/weights/mmst-cpu.mmst} threads=${THREADS:-2}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools sim_s=1200
mkdir -p "$out/sumo" "$out/scores"
# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh
# shellcheck source=scripts/runs_lib.sh
source scripts/runs_lib.sh
allow_turnarounds  # as DATA's networks are built

# Eight simulations of each training town, so that the towns are a fifth of the training windows.
town_seeds=${TOWN_SEEDS:-101 102 103 104 105 106 107 108}
towns() {  # three training towns and a held-out one (town_splits simulates them)
  close_town close-1 81 14 12 55
  close_town close-2 82 12 14 50
  close_town close-3 83 15 11 60
  close_town close-v 84 13 12 55
}
town_splits "$mmst" close "$data"
[[ -n "${DATA_ONLY:-}" ]] && exit 0

declare -A data_of=([again]="$data" [close]="$out/close-train")
read -ra arm_kinds <<<"${ARMS:-again close}"
read -ra seeds <<<"${SEEDS:-10 11}"
arms=()
for seed in "${seeds[@]}"; do
  for kind in "${arm_kinds[@]}"; do
    [[ -n "${data_of[$kind]+x}" ]] || { echo "close-junctions-experiment.sh: unknown arm '$kind' (known: again close)" >&2; exit 2; }
    EPOCHS=${EPOCHS:-3} SEED=$seed train_calibrated "$mmst" "$threads" "$out" "$kind-s$seed" "${data_of[$kind]}" "$base" \
      "$bench/val" "$prio/calib-turnarounds/data"
    arms+=("$kind-s$seed")
  done
done
score_held_out "$mmst" "$threads" "$out" "$bench" "$prio" "$base" "${arms[@]}"
score_split "$mmst" "$threads" "$out" close "$out/close-val" "$base" "${arms[@]}"
pairs=()
for arm in "${arms[@]}"; do
  [[ "$arm" == close-* && " ${arms[*]} " == *" again-${arm#close-} "* ]] && pairs+=(--pair "$arm=again-${arm#close-}")
done
held_out_report "$out" "\`$base\` (base) and the same trained further on its own data (again) or with three towns of \
close junctions (close), each seed of each at its own fitted spread and temperature; scored as served (on-road preference \
4, seed 7, fp32 generator; modes: six of 200 draws; paired: the mean per-window difference in minFDE_6 from base, with \
its standard error)." "${held_out_splits[@]}" "${close_split[@]}" "${berlin_split[@]}" "${pairs[@]}" base "${arms[@]}"
