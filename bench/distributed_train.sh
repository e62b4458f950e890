#!/usr/bin/env bash
# Data-parallel training on this machine: samples/s of one rank and of a group of two ranks (one
# LibTorch thread and one loader thread each, the same batch per rank, so the group's batch is
# twice one rank's), the share of a group step spent in the gradient all-reduce (the wait for the
# slower rank included), and per preset the ratio of compute to gradient bytes, from which the
# cost of each added machine follows for a given network. Medians over REPEATS runs, read from the
# runs' own epoch logs.
# Usage: bench/distributed_train.sh DATASET_DIR [STEPS]   (default 20 steps per run)
# Env: REPEATS (default 3), MMST (default build/bin/mmst), PRESETS (default "cpu paper").
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:?usage: distributed_train.sh DATASET_DIR [STEPS]}
steps=${2:-20}
repeats=${REPEATS:-3}
mmst=$(realpath "${MMST:-build/bin/mmst}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

field() { /usr/bin/python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline()).get(sys.argv[2], 0))' "$@"; }
median() { /usr/bin/python3 -c 'import statistics,sys; print(statistics.median(float(x) for x in sys.argv[1:]))' "$@"; }

echo "Machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1); $(date -u +%F)."
echo "$steps steps per run, median of $repeats; data: $data"
echo
echo "| preset | batch per rank | 1 rank: samples/s | 2 ranks: samples/s | 2 ranks / 1 | all-reduce share (2 ranks) | gradient MB per step | compute s per step (1 rank) | compute ms per gradient MB |"
echo "|---|---|---|---|---|---|---|---|---|"
for preset in ${PRESETS:-cpu paper}; do
  batch=32
  [[ $preset == paper ]] && batch=16
  common=(train --data "$data" --preset "$preset" --epochs 1 --max-steps "$steps" --batch "$batch" --n 32
          --threads 1 --loader-threads 1)
  one=() two=() share=() step=()
  mb=0
  for r in $(seq 1 "$repeats"); do
    rm -f "$work"/one.mmst* "$work"/two.mmst*
    "$mmst" "${common[@]}" --seed "$r" --out "$work/one.mmst" >/dev/null 2>"$work/one.err" || { cat "$work/one.err"; exit 1; }
    one+=("$(field "$work/one.mmst.log.jsonl" samples_per_second)")
    step+=("$(/usr/bin/python3 -c 'import json,sys; j=json.loads(open(sys.argv[1]).readline()); print(j["seconds"] / j["steps"])' "$work/one.mmst.log.jsonl")")
    scripts/train-group.sh 2 -- "$mmst" "${common[@]}" --seed "$r" --out "$work/two.mmst" >/dev/null 2>"$work/two.err" \
      || { cat "$work/two.err" "$work"/two.mmst.rank*.log; exit 1; }
    two+=("$(field "$work/two.mmst.log.jsonl" samples_per_second)")
    share+=("$(field "$work/two.mmst.log.jsonl" allreduce_share)")
    mb=$(sed -n 's/.*bucket(s) of \([0-9.]*\) MB in all.*/\1/p' "$work/two.mmst.rank0.log" | head -1)
  done
  /usr/bin/python3 - "$preset" "$batch" "$(median "${one[@]}")" "$(median "${two[@]}")" "$(median "${share[@]}")" "$mb" \
    "$(median "${step[@]}")" <<'PY'
import sys
preset, batch, one, two, share, mb, step = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
print(f"| {preset} | {batch} | {one:.1f} | {two:.1f} | {two / one:.2f} | {100 * share:.1f} % | {mb:.2f} | {step:.3f} | {1000 * step / mb:.0f} |")
PY
done
