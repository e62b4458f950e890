#!/usr/bin/env bash
# The on-road preference measured (docs/DIAGNOSIS.md, "On-road preference"): one checkpoint scored
# by scripts/score.sh with `--onroad C` for each C (1 = off: the model's own draws), on the same
# test windows and seeds, then one table row per C (scripts/diagnose_report.py).
# Usage: scripts/onroad-compare.sh BENCH_DIR OUT_DIR [C...]   (default C: 1 2 4 8)
# Env: MODEL (default model/weights/mmst-cpu.mmst), MMST (default build/bin/mmst), EVAL_SAMPLES
# (default 2000; 0 = the whole test split), JOBS (default 2 runs at a time, one thread each).
set -euo pipefail
cd "$(dirname "$0")/.."
[[ $# -ge 2 ]] || { echo "usage: $0 BENCH_DIR OUT_DIR [C...]" >&2; exit 2; }
bench=$1 out=$2
shift 2
candidates=("$@")
((${#candidates[@]})) || candidates=(1 2 4 8)
model=${MODEL:-model/weights/mmst-cpu.mmst} mmst=${MMST:-build/bin/mmst} eval_n=${EVAL_SAMPLES:-2000}
mkdir -p "$out"
i=0
for c in "${candidates[@]}"; do
  MMST=$mmst EVAL_SAMPLES=$eval_n THREADS=1 scripts/score.sh "$model" "$bench/test" "$out/onroad-$c" --onroad "$c" &
  if ((++i % ${JOBS:-2} == 0)); then wait; fi
done
wait
"$mmst" eval --baseline cv --data "$bench/test" --k 1 --max-samples "$eval_n" --json "$out/cv.eval.json" >/dev/null 2>&1
names=()
for c in "${candidates[@]}"; do names+=("onroad-$c"); done
{
  echo "Model: $model; $( ((eval_n)) && echo "the first $eval_n" || echo "all the") Berlin test windows; machine: $(nproc) cores,"
  echo "$(lscpu | sed -n 's/^Model name: *//p' | head -1); $(date -u +%Y-%m-%d). Row onroad-C: --onroad C."
  echo
  /usr/bin/python3 scripts/diagnose_report.py "$out" "${names[@]}"
} | tee "$out/table.md"
