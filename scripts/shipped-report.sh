#!/usr/bin/env bash
# The shipped model on the whole Berlin test split, against the goals of docs/RESULTS.md: samples at
# k = 1 .. 200, weighted modes (200 draws) at k = 1, 5, 10, k up to 8192 on the first 500 windows
# (does minADE_k still fall?), constant velocity, the physics oracle and the ground truth (the floor of
# OffRoadRate: how often real futures leave the drawn drivable area) on the same windows.
# (The learned baselines at an equal training budget, on shared windows: scripts/budget-compare.sh.)
# Also the six modes the way a caller asking for them gets them (brier-minFDE_6, the top mode's
# calibration at the checkpoint's fitted temperature), with the vehicle ahead of every window, and
# those of REFERENCE (the model shipped before) for the goals that compare with it.
# Usage: scripts/shipped-report.sh BENCH_DIR OUT_DIR [MODEL]   (default model/weights/mmst-cpu.mmst)
#   Env: THREADS (2), MMST (build/bin/mmst), ONROAD (4: the server's default on-road preference),
#   REFERENCE (a checkpoint; unset: no comparison).
# Writes OUT_DIR/*.json and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: shipped-report.sh BENCH_DIR OUT_DIR [MODEL]}
out=${2:?usage: shipped-report.sh BENCH_DIR OUT_DIR [MODEL]}
model=${3:-model/weights/mmst-cpu.mmst}
mmst=${MMST:-build/bin/mmst}
threads=${THREADS:-2}
mkdir -p "$out"
fresh() { [[ -f "$1" && "$1" -nt "$model" ]]; }
fresh "$out/samples.json" || "$mmst" eval --model "$model" --data "$bench/test" --k 1,5,10,20,50,100,200 --seed 7 \
  --threads "$threads" --json "$out/samples.json" >/dev/null
fresh "$out/modes.json" || "$mmst" eval --model "$model" --data "$bench/test" --k 1,5,10 --modes 200 --seed 7 \
  --threads "$threads" --json "$out/modes.json" >/dev/null
# As the server answers by default (--onroad-candidates 4, docs/DIAGNOSIS.md "On-road preference").
onroad=${ONROAD:-4}
fresh "$out/samples-onroad.json" || "$mmst" eval --model "$model" --data "$bench/test" --k 1,5,10,20,50,100,200 \
  --seed 7 --onroad "$onroad" --threads "$threads" --json "$out/samples-onroad.json" >/dev/null
fresh "$out/modes-onroad.json" || "$mmst" eval --model "$model" --data "$bench/test" --k 1,5,10 --modes 200 --seed 7 \
  --onroad "$onroad" --threads "$threads" --json "$out/modes-onroad.json" >/dev/null
fresh "$out/modes6-onroad.json" || "$mmst" eval --model "$model" --data "$bench/test" --k 1,6 --modes 200 --seed 7 \
  --onroad "$onroad" --threads "$threads" --json "$out/modes6-onroad.json" --per-window "$out/modes6-onroad.jsonl" >/dev/null
if [[ -n "${REFERENCE:-}" && ! -f "$out/reference-modes6-onroad.json" ]]; then
  "$mmst" eval --model "$REFERENCE" --data "$bench/test" --k 1,6 --modes 200 --seed 7 --onroad "$onroad" \
    --threads "$threads" --json "$out/reference-modes6-onroad.json" >/dev/null
fi
fresh "$out/large-k.json" || "$mmst" eval --model "$model" --data "$bench/test" --max-samples 500 --seed 7 \
  --k 1,16,64,256,1024,4096,8192 --threads "$threads" --json "$out/large-k.json" >/dev/null
for b in cv oracle truth; do
  [[ -f "$out/$b.json" ]] || "$mmst" eval --baseline "$b" --data "$bench/test" --k 1 --json "$out/$b.json" \
    --per-window "$out/$b.jsonl" >/dev/null
done
[[ -f "$out/cv-500.json" ]] || "$mmst" eval --baseline cv --data "$bench/test" --k 1 --max-samples 500 \
  --json "$out/cv-500.json" >/dev/null
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 scripts/shipped_report.py "$out" "$model" "$machine" >"$out/report.md"
cat "$out/report.md"
