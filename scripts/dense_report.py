#!/usr/bin/env python3
"""The dense-traffic pair (scripts/dense-traffic-experiment.sh) on the benchmark's own Berlin test
split (windows that move at least 0.5 m, as docs/RESULTS.md scores), beside the shipped model.
Usage: dense_report.py BENCH_DIR ARMS_DIR   (reads ARMS_DIR/std/*.json)"""
import sys
from pathlib import Path

from report_lib import load as load_from, modes_cell, samples_cell

std = Path(sys.argv[2]) / "std"


def load(name):
    return load_from(std, name)


cv = load("cv")["minADE"]["1"]
print(f"\nThe benchmark's own Berlin test split ({load('cv')['samples']} windows, {sys.argv[1]}/test), as served:\n")
print("| model | samples minADE_1 / 5 / 10 | top mode minADE_1 / CV | modes minADE_6, minFDE_6, brier-minFDE_6 | "
      "top-mode ECE | OffRoadRate (samples) |")
print("|---|---|---|---|---|---|")
for name in ("shipped", "control", "neighbors"):
    s, m = load(f"{name}-samples"), load(f"{name}-modes")
    print(f"| {name} | {samples_cell(s)} | {m['minADE']['1']:.2f} ({m['minADE']['1'] / cv:.2f}x) | {modes_cell(m)} | "
          f"{m['topMode']['6']['ece']:.3f} | {s['offRoadRate']:.3f} |")
