#!/usr/bin/env python3
"""Where a step's time goes, by LibTorch operation: reads a Chrome trace written by LibTorch's
profiler (model_bench writes one training step's when MMST_BENCH_TRACE names a file) and prints
each operation's self time (its own time less that of the operations it called), largest first.

Usage: bench/op_profile.py TRACE [TOP]   (TOP rows, default 25)
  MMST_BENCH_TRACE=/tmp/step.trace MMST_BENCH_THREADS=1 build/bin/model_bench \\
      --benchmark_filter='BM_TrainBatch/cpu/agents:64' --benchmark_min_time=0.1
  bench/op_profile.py /tmp/step.trace
"""
import collections
import json
import sys


def self_times(events):
    """Self time and call count per name; events nest by time within one thread."""
    by_thread = collections.defaultdict(list)
    for e in events:
        if e.get("ph") == "X":
            by_thread[e.get("tid")].append((float(e["ts"]), float(e["dur"]), e["name"]))
    total = collections.Counter()
    calls = collections.Counter()
    wall = 0.0
    for spans in by_thread.values():
        spans.sort(key=lambda s: (s[0], -s[1]))
        stack = []  # [end, name, time of direct children]
        def close(frame):
            end, name, children, dur = frame
            total[name] += dur - children
            if stack:
                stack[-1][2] += dur
        for start, dur, name in spans:
            while stack and stack[-1][0] <= start:
                close(stack.pop())
            if not stack:
                wall += dur
            stack.append([start + dur, name, 0.0, dur])
            calls[name] += 1
        while stack:
            close(stack.pop())
    return total, calls, wall


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    top = int(sys.argv[2]) if len(sys.argv) > 2 else 25
    with open(sys.argv[1]) as f:
        events = json.load(f)
    total, calls, wall = self_times(events)
    print(f"profiled time {wall / 1e3:.1f} ms (top-level operations, all threads)")
    print()
    print("| operation | self time, ms | share | calls |")
    print("|---|---|---|---|")
    for name, t in total.most_common(top):
        print(f"| {name} | {t / 1e3:.2f} | {100 * t / wall:.1f} % | {calls[name]} |")


if __name__ == "__main__":
    main()
