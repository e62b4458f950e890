#!/usr/bin/env bash
# How an answer's modes are built and how their probabilities are calibrated, on one model's draws
# (docs/DIAGNOSIS.md, "Modes and their probabilities"): one mode as the draws' mean or their
# point-wise geometric median, six modes from one k-means++ seeding or the tightest of five, and the
# probability temperature fitted on validation (netgenerate networks) or on the calib split
# (held-out procedural towns), by the best mode's likelihood or by least ECE. Every run is as
# served (on-road preference 4, 200 draws, the fp32 generator), at T = 1, so that the report can
# apply any temperature to the same modes.
# With EVERY (a Berlin split with every window kept: scripts/dense-traffic-experiment.sh's
# DENSE_DIR/bench/test) it also builds the calib towns with every window kept and measures one
# temperature against two (standing / moving by the speed at t) on both kinds of window.
# Usage: scripts/modes-experiment.sh BENCH_DIR OUT_DIR [MODEL]   (default model/weights/mmst-cpu.mmst)
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (val/, calib/, test/, sumo/). Env: THREADS (2), MMST,
#   SEEDS ("7 8 9": Berlin's seeds), EVERY (unset: not measured).
# Writes OUT_DIR/<split>-<variant>-s<seed>.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
(($# >= 2)) || { echo "usage: modes-experiment.sh BENCH_DIR OUT_DIR [MODEL]" >&2; exit 2; }
bench=$1 out=$2 model=${3:-model/weights/mmst-cpu.mmst} mmst=${MMST:-build/bin/mmst} threads=${THREADS:-2}
mkdir -p "$out"
declare -A variant=([mean-r1]="--one-mode mean --mode-restarts 1" [median-r1]="--one-mode median --mode-restarts 1"
                    [median-r5]="--one-mode median --mode-restarts 5")
run() {  # run SPLIT VARIANT SEED [DATA]
  local name=$out/$1-$2-s$3
  [[ -f "$name.json" ]] && return
  # shellcheck disable=SC2086
  "$mmst" eval --model "$model" --data "${4:-$bench/$1}" --k 1,6 --modes 200 --onroad 4 --seed "$3" --max-samples 0 \
    --threads "$threads" --generator-precision fp32 --mode-temperature 1 ${variant[$2]} --json "$name.json" \
    --per-window "$name.jsonl" >/dev/null 2>&1
}
for split in val calib test; do
  for v in mean-r1 median-r1 median-r5; do run "$split" "$v" 7; done
done
for seed in ${SEEDS:-7 8 9}; do
  for v in median-r1 median-r5; do run test "$v" "$seed"; done
done
if [[ -n "${EVERY:-}" ]]; then
  [[ -f "$out/calib-every/dataset.json" ]] || "$mmst" data sumo --net "$bench/sumo/town-v1.net.xml" \
    --fcd "$bench/sumo/town-v1.fcd.xml.gz" --net "$bench/sumo/town-v2.net.xml" --fcd "$bench/sumo/town-v2.fcd.xml.gz" \
    --stride-steps 10 --min-travel 0 --out "$out/calib-every" >/dev/null 2>&1
  run calib-every median-r1 7 "$out/calib-every"
  run test-every median-r1 7 "$EVERY"
fi
[[ -f "$out/cv.json" ]] || "$mmst" eval --baseline cv --data "$bench/test" --k 1 --json "$out/cv.json" >/dev/null 2>&1
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 scripts/modes_report.py "$out" "$model" "$machine" "${SEEDS:-7 8 9}" >"$out/report.md"
cat "$out/report.md"
