#!/usr/bin/env python3
"""The neighbours experiment's tables (scripts/neighbors-experiment.sh): both arms as served on the
Berlin test split, and every window's figures split by the vehicle ahead in the lane.
Usage: neighbors_report.py OUT_DIR MACHINE [EXTRA_ARM...]: extra arms (OUT_DIR/ARM-samples.json and
ARM-modes.json[l], e.g. another model scored on the same windows) join both tables."""
import json
import sys
from pathlib import Path


def load(out, name):
    return json.loads((out / f"{name}.json").read_text())


def windows(out, name):
    return [json.loads(line) for line in (out / f"{name}.jsonl").read_text().splitlines() if line]


def split_of(leader):
    if leader is None:
        return "no vehicle ahead within 40 m"
    return "vehicle ahead 15 - 40 m" if leader >= 15 else "vehicle ahead under 15 m"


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
        top = m["topMode"]["6"]
        print(f"| {arm} | {s['minADE']['1']:.2f} / {s['minADE']['5']:.2f} / {s['minADE']['10']:.2f} | "
              f"{s['minADE']['10'] / cv1:.2f}x | {m['minADE']['1']:.2f} / {cv1:.2f} = {m['minADE']['1'] / cv1:.2f}x | "
              f"{m['minADE']['6']:.2f}, {m['minFDE']['6']:.2f}, {m['brierMinFDE']['6']:.2f} | "
              f"{top['ece']:.3f} ({top['probability']:.2f}, {top['best']:.2f}) | {s['offRoadRate']:.3f} |")
    print("\nSplit by the vehicle ahead in the lane at t (a neighbour within 1.75 m sideways, heading within 45 degrees):\n")
    cvw = {w["index"]: w for w in windows(out, "cv")}
    rows = {}
    arms = ["control", "neighbors"] + extra
    for arm in arms:
        for w in windows(out, f"{arm}-modes"):
            split = split_of(w["leader_m"])
            r = rows.setdefault(split, {"n": 0, "cv": 0.0, **{a: 0.0 for a in arms}})
            if arm == "control":
                r["n"] += 1
                r["cv"] += cvw[w["index"]]["minADE"]["1"]
            r[arm] += w["minADE"]["1"]
    total = sum(r["n"] for r in rows.values())
    print("| windows | share | CV minADE_1 | control top mode | neighbours top mode | control / CV | neighbours / CV |"
          + "".join(f" {a} top mode (/ CV) |" for a in extra))
    print("|---|---|---|---|---|---|---|" + "---|" * len(extra))
    for split in ("no vehicle ahead within 40 m", "vehicle ahead 15 - 40 m", "vehicle ahead under 15 m"):
        if split not in rows:
            continue
        r = rows[split]
        n = r["n"]
        print(f"| {split} | {100 * n / total:.0f} % | {r['cv'] / n:.2f} | {r['control'] / n:.2f} | "
              f"{r['neighbors'] / n:.2f} | {r['control'] / r['cv']:.2f}x | {r['neighbors'] / r['cv']:.2f}x |"
              + "".join(f" {r[a] / n:.2f} ({r[a] / r['cv']:.2f}x) |" for a in extra))
    print("\n(neighbors-hidden: the neighbours arm with every window built as if alone on the road.)")
    for arm in ("control", "neighbors"):
        log = [json.loads(line) for line in (out / f"{arm}.mmst.log.jsonl").read_text().splitlines() if line]
        log += [json.loads(line) for line in (out / f"{arm}-annealed.mmst.log.jsonl").read_text().splitlines() if line]
        print(f"\n{arm}: {len(log)} epochs of {log[-1]['steps']} steps (the last annealed), validation minADE_10 by "
              "epoch: " + ", ".join(f"{e['val']['minADE']['10']:.3f}" for e in log)
              + f"; {sum(e['seconds'] for e in log) / 60:.1f} training minutes")


if __name__ == "__main__":
    main()
