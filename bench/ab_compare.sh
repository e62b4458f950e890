#!/usr/bin/env bash
# Two builds of a benchmark binary against each other on a shared, noisy machine: the two run
# alternately, ROUNDS rounds of one repetition each, and each row's median real time per build (with
# its range), their ratio (B / A) and the median of the per-round ratios are printed. Build A beside
# B with a git worktree of the base commit (`git worktree add /tmp/base HEAD~1`, its own build
# directory: ccache makes that quick).
# Usage: bench/ab_compare.sh BIN_A BIN_B FILTER   env ROUNDS (default 5), MMST_BENCH_THREADS
set -euo pipefail
[[ $# -eq 3 ]] || { echo "usage: $0 BIN_A BIN_B FILTER" >&2; exit 2; }
a=$1 b=$2 filter=$3 rounds=${ROUNDS:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for ((r = 0; r < rounds; ++r)); do
  for side in a b; do
    bin=$a; [[ $side == b ]] && bin=$b
    "$bin" --benchmark_filter="$filter" --benchmark_format=json >"$work/$side$r.json" 2>/dev/null
  done
done
/usr/bin/python3 - "$work" "$rounds" "$a" "$b" <<'PY'
import json, statistics, sys
work, rounds, a, b = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
times = {"a": {}, "b": {}}
for side in times:
    for r in range(rounds):
        for row in json.load(open(f"{work}/{side}{r}.json"))["benchmarks"]:
            times[side].setdefault(row["name"], []).append(row["real_time"])
print(f"A = {a}\nB = {b}\n{rounds} alternating rounds, medians (real time, the benchmark's unit), the\n"
      "range over the rounds beside each, and the median of the per-round ratios\n")
print("| benchmark | A | A range | B | B range | B / A | per-round B / A |\n|---|---|---|---|---|---|---|")
for name, ta in times["a"].items():
    tb = times["b"].get(name)
    if not tb:
        continue
    ma, mb = statistics.median(ta), statistics.median(tb)
    paired = statistics.median(y / x for x, y in zip(ta, tb))
    print(f"| {name} | {ma:.3f} | {min(ta):.3f} - {max(ta):.3f} | {mb:.3f} | {min(tb):.3f} - {max(tb):.3f} "
          f"| {mb / ma:.2f}x | {paired:.2f}x |")
PY
