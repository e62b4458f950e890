#!/usr/bin/env python3
"""The neighbours experiment's tables (scripts/neighbors-experiment.sh): both arms as served on the
Berlin test split, and every window's figures split by the vehicle ahead in the lane.
Usage: neighbors_report.py OUT_DIR MACHINE [EXTRA_ARM...]: extra arms (OUT_DIR/ARM-samples.json and
ARM-modes.json[l], e.g. another model scored on the same windows) join both tables."""
import sys
from pathlib import Path

from report_lib import LEADER_SPLITS, ece_cell, jsonl, load, modes_cell, samples_cell, top_mode_by_leader


def main():
    out, machine = Path(sys.argv[1]), sys.argv[2]
    cv = load(out, "cv")
    cv1 = cv["minADE"]["1"]
    print(f"Berlin test split, {cv['samples']} windows, seed 7, on-road preference as served; {machine}.\n")
    print("| arm | samples minADE_1 / 5 / 10 | minADE_10 / CV | top mode minADE_1 / CV | modes minADE_6, minFDE_6, brier-minFDE_6 | top-mode ECE (p, best) | OffRoadRate (samples) |")
    print("|---|---|---|---|---|---|---|")
    extra = sys.argv[3:]
    for arm in ["control", "neighbors", "neighbors-hidden"] + extra:
        s, m = load(out, f"{arm}-samples"), load(out, f"{arm}-modes")
        print(f"| {arm} | {samples_cell(s)} | {s['minADE']['10'] / cv1:.2f}x | "
              f"{m['minADE']['1']:.2f} / {cv1:.2f} = {m['minADE']['1'] / cv1:.2f}x | {modes_cell(m)} | {ece_cell(m)} | "
              f"{s['offRoadRate']:.3f} |")
    print("\nSplit by the vehicle ahead in the lane at t (a neighbour within 1.75 m sideways, heading within 45 degrees):\n")
    rows = top_mode_by_leader(out, ["control", "neighbors"] + extra)
    total = sum(r["n"] for r in rows.values())
    print("| windows | share | CV minADE_1 | control top mode | neighbours top mode | control / CV | neighbours / CV |"
          + "".join(f" {a} top mode (/ CV) |" for a in extra))
    print("|---|---|---|---|---|---|---|" + "---|" * len(extra))
    for split in LEADER_SPLITS:
        if split not in rows:
            continue
        r = rows[split]
        n = r["n"]
        print(f"| {split} | {100 * n / total:.0f} % | {r['cv'] / n:.2f} | {r['control'] / n:.2f} | "
              f"{r['neighbors'] / n:.2f} | {r['control'] / r['cv']:.2f}x | {r['neighbors'] / r['cv']:.2f}x |"
              + "".join(f" {r[a] / n:.2f} ({r[a] / r['cv']:.2f}x) |" for a in extra))
    print("\n(neighbors-hidden: the neighbours arm with every window built as if alone on the road.)")
    for arm in ("control", "neighbors"):
        log = jsonl(out / f"{arm}.mmst.log.jsonl") + jsonl(out / f"{arm}-annealed.mmst.log.jsonl")
        print(f"\n{arm}: {len(log)} epochs of {log[-1]['steps']} steps (the last annealed), validation minADE_10 by "
              "epoch: " + ", ".join(f"{e['val']['minADE']['10']:.3f}" for e in log)
              + f"; {sum(e['seconds'] for e in log) / 60:.1f} training minutes")


if __name__ == "__main__":
    main()
