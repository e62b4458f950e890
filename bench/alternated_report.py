#!/usr/bin/env python3
"""The report of a benchmark that alternates servers (bench/batching_gain.sh,
bench/neighbors_cost.sh, bench/served_defaults.sh): every mmst-load run, the medians, and the
median of the per-round ratios of each mode's throughput and p99 to the last mode's.

Usage: alternated_report.py OUT_DIR ROUNDS A B [C ...] TITLE   (reads OUT_DIR/MODE-ROUND.json)
"""
import json
import os
import statistics
import sys


def main():
    out, rounds, modes, title = sys.argv[1], int(sys.argv[2]), sys.argv[3:-1], sys.argv[-1]
    print(f"{os.cpu_count()} CPUs; {title}; {rounds} rounds (reports in {out})")
    width = max(8, max(len(m) for m in modes))
    print(f"round  {'mode':<{width}} trajectories/s  p50_ms  p99_ms  errors")
    tps = {m: [] for m in modes}
    p99 = {m: [] for m in modes}
    for r in range(1, rounds + 1):
        for mode in modes:
            rep = json.load(open(f"{out}/{mode}-{r}.json"))
            tps[mode].append(rep["trajectories_per_s"])
            p99[mode].append(rep["latency_ms"]["p99"])
            errors = sum(rep.get("errors", {}).values())
            print(f"{r:<6} {mode:<{width}} {rep['trajectories_per_s']:14.0f} {rep['latency_ms']['p50']:7.1f} "
                  f"{rep['latency_ms']['p99']:7.1f}  {errors}")
    print("median trajectories/s: " + ", ".join(f"{m} {statistics.median(tps[m]):.0f}" for m in modes))
    print("median p99 ms: " + ", ".join(f"{m} {statistics.median(p99[m]):.1f}" for m in modes))
    ref = modes[-1]
    for m in modes[:-1]:
        ratios = [x / y for x, y in zip(tps[m], tps[ref])]
        tails = [x / y for x, y in zip(p99[m], p99[ref])]
        print(f"{m} / {ref}, median of {rounds} rounds: {statistics.median(ratios):.3f}x "
              f"(rounds: {', '.join(f'{x:.3f}' for x in ratios)}); p99 {statistics.median(tails):.3f}x "
              f"(rounds: {', '.join(f'{x:.3f}' for x in tails)})")


if __name__ == "__main__":
    main()
