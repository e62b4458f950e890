#!/usr/bin/env python3
"""How a dataset's vehicles change speed over the horizon, and how far short the model's one mode
ends (docs/DIAGNOSIS.md, "What the modes' k-means measures" and "Berlin's free roads").

For each split, by the speed at t (report_lib.SPEED_BUCKETS): the windows, the mean change of speed
from t to the horizon's end (each over its last step), the shares that slow or speed up by more than
2 m/s, and, given `mmst eval --per-window` output for the same windows, the median error along the
truth's travel of the one mode (`finalError` at k = 1: < 0, it ends short) and the six modes' minFDE_6.
Speeds come from the samples' own points (samples.jsonl), the window from dataset.json.
Usage: speed_change.py [--every N] LABEL=DATASET_DIR[=PER_WINDOW_JSONL] ...
  --every N: every Nth window only (a large training split).
Prints a markdown table.
"""
import argparse
import json
import math
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import SPEED_BUCKETS, jsonl, speed_bucket  # noqa: E402


def speed(sample, i):
    """The speed over the step ending at point i."""
    dt = sample["t"][i] - sample["t"][i - 1]
    return math.hypot(sample["x"][i] - sample["x"][i - 1], sample["y"][i] - sample["y"][i - 1]) / dt


def rows(dataset, per_window, every):
    window = json.loads((Path(dataset) / "dataset.json").read_text())["window"]
    now = window["history_steps"] - 1
    scored = {w["index"]: w for w in jsonl(per_window)} if per_window else {}
    buckets = defaultdict(list)
    with open(Path(dataset) / "samples.jsonl") as f:
        for n, line in enumerate(f):
            if n % every:
                continue
            s = json.loads(line)
            v0, v1 = speed(s, now), speed(s, len(s["t"]) - 1)
            w = scored.get(n)
            if per_window and (w is None or w["key"] != s["key"]):
                sys.exit(f"speed_change.py: {per_window} does not hold window {n} ({s['key']}) of {dataset}")
            buckets[speed_bucket(v0)].append((v1 - v0, w))
    return buckets


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("splits", nargs="+", help="LABEL=DATASET_DIR[=PER_WINDOW_JSONL]")
    a = ap.parse_args()
    print("| split | speed at t (m/s) | windows | mean speed change (m/s) | slow by > 2 m/s | speed up by > 2 m/s | "
          "one mode: median along (m) | minFDE_6 |")
    print("|---|---|---|---|---|---|---|---|")
    for spec in a.splits:
        label, dataset, *per = spec.split("=")
        buckets = rows(dataset, per[0] if per else None, a.every)
        for b in SPEED_BUCKETS:
            r = buckets.get(b, [])
            if not r:
                continue
            dv = [x for x, _ in r]
            scored = [w for _, w in r if w is not None]
            along = f"{statistics.median(w['finalError']['1']['along'] for w in scored):+.1f}" if scored else "-"
            fde = f"{statistics.mean(w['minFDE']['6'] for w in scored):.2f}" if scored else "-"
            print(f"| {label} | {b} | {len(r)} | {statistics.mean(dv):+.2f} | {sum(x < -2 for x in dv) / len(r):.2f} | "
                  f"{sum(x > 2 for x in dv) / len(r):.2f} | {along} | {fde} |")


if __name__ == "__main__":
    main()
