#!/usr/bin/env python3
"""The report of scripts/train-mixed.sh: the fine-tuned model against its base on both Berlin test
splits (the benchmark's, of windows that move at least 0.5 m; and every window), as served, with
the top mode split by the vehicle ahead in the lane.
Usage: mixed_report.py OUT_DIR MACHINE"""
import sys
from pathlib import Path

from report_lib import LEADER_SPLITS, ece_cell, jsonl, load, modes_cell, samples_cell, top_mode_by_leader

out, machine = Path(sys.argv[1]), sys.argv[2]

print(f"Seed 7, on-road preference 4 (as served), modes of 200 draws; {machine}.\n")
for split, title in (("std", "the benchmark's test split (windows that move)"), ("all", "every window of the Berlin run")):
    cv = load(out / split, "cv")
    cv1 = cv["minADE"]["1"]
    print(f"### Berlin, {title}: {cv['samples']} windows, constant velocity minADE_1 {cv1:.2f}\n")
    print("| model | samples minADE_1 / 5 / 10 | top mode minADE_1 (/ CV) | modes minADE_6, minFDE_6, brier-minFDE_6 | "
          "top-mode ECE (p, best) | OffRoadRate (samples) |")
    print("|---|---|---|---|---|---|")
    for name in ("base", "mixed"):
        s, m = load(out / split, f"{name}-samples"), load(out / split, f"{name}-modes")
        print(f"| {name} | {samples_cell(s)} | {m['minADE']['1']:.2f} ({m['minADE']['1'] / cv1:.2f}x) | "
              f"{modes_cell(m)} | {ece_cell(m)} | {s['offRoadRate']:.3f} |")
    rows = top_mode_by_leader(out / split, ["base", "mixed"])
    total = sum(r["n"] for r in rows.values())
    print("\n| windows | share | CV minADE_1 | base top mode (/ CV) | mixed top mode (/ CV) |\n|---|---|---|---|---|")
    for key in LEADER_SPLITS:
        if key in rows:
            r = rows[key]
            print(f"| {key} | {100 * r['n'] / total:.0f} % | {r['cv'] / r['n']:.2f} | {r['base'] / r['n']:.2f} "
                  f"({r['base'] / r['cv']:.2f}x) | {r['mixed'] / r['n']:.2f} ({r['mixed'] / r['cv']:.2f}x) |")
    print()
constant, annealed = jsonl(out / "mixed.mmst.log.jsonl"), jsonl(out / "mixed-annealed.mmst.log.jsonl")
log = constant + annealed
print(f"Fine-tune: {len(log)} epochs of {log[-1]['steps']} steps (the last {len(annealed)} annealed); "
      "validation minADE_10 by epoch: " + ", ".join(f"{e['val']['minADE']['10']:.3f}" for e in log)
      + f"; {sum(e['seconds'] for e in log) / 60:.1f} training minutes.")
