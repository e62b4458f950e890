#!/usr/bin/env bash
# Training throughput of every model through the real `mmst train` loop on a real dataset: samples
# per second and the share of each step spent waiting for the data loader (features are cut by the
# loader's threads while the model trains), from the run's own epoch log. Medians over REPEATS runs.
# Usage: bench/train_throughput.sh DATASET_DIR [STEPS]   (default 30 steps of batch 64 per run)
# Env: REPEATS (default 3), LOADER_THREADS (default 2), MMST (default build/bin/mmst).
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:?usage: train_throughput.sh DATASET_DIR [STEPS]}
steps=${2:-30}
repeats=${REPEATS:-3}
mmst=${MMST:-build/bin/mmst}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() {  # run LABEL ARGS...
  local label=$1; shift
  local rates=() shares=()
  for r in $(seq 1 "$repeats"); do
    rm -f "$work/m.mmst"*
    "$mmst" train --data "$data" --out "$work/m.mmst" --epochs 1 --max-steps "$steps" --batch 64 \
      --loader-threads "${LOADER_THREADS:-2}" --seed "$r" "$@" >/dev/null 2>"$work/err" || { cat "$work/err"; exit 1; }
    rates+=("$(/usr/bin/python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["samples_per_second"])' "$work/m.mmst.log.jsonl")")
    shares+=("$(/usr/bin/python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["loader_wait_share"])' "$work/m.mmst.log.jsonl")")
  done
  /usr/bin/python3 - "$label" "${rates[*]}" "${shares[*]}" <<'PY'
import statistics, sys
label, rates, shares = sys.argv[1], [float(x) for x in sys.argv[2].split()], [float(x) for x in sys.argv[3].split()]
print(f"| {label} | {statistics.median(rates):.0f} | {100 * statistics.median(shares):.1f} % |")
PY
}
echo "Machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1); $steps steps of batch 64, median of $repeats"
echo
echo "| model | samples/s | loader wait share |"
echo "|---|---|---|"
run "MMST cpu (n 32, SPS)" --preset cpu
run "MMST paper (n 32, SPS)" --preset paper
run "MTP 16 modes, ResNet-18 (Adam)" --preset cpu --kind mtp --modes 16 --optimizer adam
run "CoverNet eps 4, ResNet-18 (Adam)" --preset cpu --kind covernet --epsilon 4 --optimizer adam
run "MTP 16 modes, ResNet-50 (Adam)" --preset cpu --kind mtp --modes 16 --backbone resnet50 --optimizer adam
