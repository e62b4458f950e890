#!/usr/bin/env python3
"""The report of a benchmark that alternates two servers (bench/batching_gain.sh,
bench/neighbors_cost.sh): every mmst-load run, the medians, and the median of the per-round ratios.

Usage: alternated_report.py OUT_DIR ROUNDS A B TITLE   (reads OUT_DIR/{A,B}-ROUND.json)
"""
import json
import os
import statistics
import sys


def main():
    out, rounds, a, b, title = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
    print(f"{os.cpu_count()} CPUs; {title}; {rounds} rounds (reports in {out})")
    print(f"round  {'mode':<8} trajectories/s  p50_ms  p99_ms  errors")
    tps = {a: [], b: []}
    for r in range(1, rounds + 1):
        for mode in (a, b):
            rep = json.load(open(f"{out}/{mode}-{r}.json"))
            tps[mode].append(rep["trajectories_per_s"])
            errors = sum(rep.get("errors", {}).values())
            print(f"{r:<6} {mode:<8} {rep['trajectories_per_s']:14.0f} {rep['latency_ms']['p50']:7.1f} "
                  f"{rep['latency_ms']['p99']:7.1f}  {errors}")
    ratios = [x / y for x, y in zip(tps[a], tps[b])]
    print(f"median trajectories/s: {a} {statistics.median(tps[a]):.0f}, {b} {statistics.median(tps[b]):.0f}")
    print(f"{a} / {b}, median of {rounds} rounds: {statistics.median(ratios):.3f}x "
          f"(rounds: {', '.join(f'{x:.3f}' for x in ratios)})")


if __name__ == "__main__":
    main()
