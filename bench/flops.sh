#!/usr/bin/env bash
# The model against the machine's arithmetic limit, in one run: sgemm (2048^2, float32, the same
# LibTorch and BLAS) and the FLOP/s of encode, decode and a training step at batches of 1, 8 and 64
# agents (training: 2, 8, 64), with 1 and 2 LibTorch threads, each as a share of the same thread
# count's sgemm (and that sgemm again with OPENBLAS_CORETYPE unset, for machines that pin OpenBLAS to an
# older kernel). FLOPs are counted from the layer shapes (model/mmst/flops.h); medians of REPEATS.
# Encode and training step also run on the reference path (LibTorch operations instead of the fused
# kernels, the default convolution layout; model/mmst/capsules.h) in the same run, and the last table
# gives their time ratios.
# Usage: bench/flops.sh [PRESETS]   (default "cpu paper"); env REPEATS (default 3), MODEL_BENCH.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${MODEL_BENCH:-build/bin/model_bench}
presets=${1:-cpu paper}
repeats=${REPEATS:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
filter="BM_Sgemm"
for p in $presets; do filter="$filter|BM_(Encode|Decode|TrainBatch)/$p/|BM_(Encode|TrainBatch)/${p}_reference/"; done
for t in 1 2; do
  MMST_BENCH_THREADS=$t "$bench" --benchmark_filter="$filter" --benchmark_repetitions="$repeats" \
    --benchmark_report_aggregates_only=true --benchmark_format=json >"$work/t$t.json" 2>/dev/null
  # The same sgemm with OpenBLAS choosing its kernel for this CPU (some machines pin an older one
  # with OPENBLAS_CORETYPE; oneDNN's convolutions are not bound by it).
  env -u OPENBLAS_CORETYPE MMST_BENCH_THREADS=$t "$bench" --benchmark_filter=BM_Sgemm --benchmark_repetitions="$repeats" \
    --benchmark_report_aggregates_only=true --benchmark_format=json >"$work/auto$t.json" 2>/dev/null
done
/usr/bin/python3 - "$work" "$repeats" <<'PY'
import json, os, platform, re, subprocess, sys
work, repeats = sys.argv[1], sys.argv[2]
cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
model = re.search(r"Model name:\s*(.*)", cpu)
print(f"Machine: {os.cpu_count()} cores, {model.group(1) if model else platform.processor()}; medians of {repeats}; "
      f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '(unset)')}.")
rows = {}
sgemm = {}
for t in (1, 2):
    for b in json.load(open(f"{work}/t{t}.json"))["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        name = b["run_name"].replace("/real_time", "")
        flops = b["FLOP/s"]
        if name.startswith("BM_Sgemm"):
            sgemm[t] = flops
            continue
        rows.setdefault(name, {})[t] = (b["real_time"], b["time_unit"], flops)
auto = {}
for t in (1, 2):
    for b in json.load(open(f"{work}/auto{t}.json"))["benchmarks"]:
        if b.get("aggregate_name") == "median":
            auto[t] = b["FLOP/s"]
print()
print("| sgemm 2048^2 | 1 thread | 2 threads |")
print("|---|---|---|")
print(f"| GFLOP/s (the shares below) | {sgemm[1] / 1e9:.1f} | {sgemm[2] / 1e9:.1f} |")
print(f"| GFLOP/s, OPENBLAS_CORETYPE unset | {auto[1] / 1e9:.1f} | {auto[2] / 1e9:.1f} |")
print()
print("| part | time, 1 thread | GFLOP/s | share of sgemm | time, 2 threads | GFLOP/s | share of sgemm |")
print("|---|---|---|---|---|---|---|")
def label_of(name):
    return name.replace("BM_", "").replace("TrainBatch", "train step")
for name, by_t in rows.items():
    if "_reference/" in name:
        continue
    label = label_of(name)
    cells = []
    for t in (1, 2):
        time, unit, flops = by_t[t]
        cells += [f"{time:.2f} {unit}", f"{flops / 1e9:.1f}", f"{100 * flops / sgemm[t]:.0f} %"]
    print(f"| {label} | " + " | ".join(cells) + " |")
print()
print("| part | reference path / fast path, time, 1 thread | 2 threads |")
print("|---|---|---|")
for name, by_t in rows.items():
    if "_reference/" not in name:
        continue
    fused = rows.get(name.replace("_reference/", "/"))
    if fused is None:
        continue
    ratios = [f"{by_t[t][0] / fused[t][0]:.2f}x ({by_t[t][0]:.2f} -> {fused[t][0]:.2f} {by_t[t][1]})" for t in (1, 2)]
    print(f"| {label_of(name.replace('_reference/', '/'))} | " + " | ".join(ratios) + " |")
PY
