#!/usr/bin/env python3
"""The report of scripts/train-mixed.sh: the fine-tuned model against its base on both Berlin test
splits (the benchmark's, of windows that move at least 0.5 m; and every window), as served, with
the top mode split by the vehicle ahead in the lane.
Usage: mixed_report.py OUT_DIR MACHINE"""
import json
import sys
from pathlib import Path

out, machine = Path(sys.argv[1]), sys.argv[2]


def load(split, name):
    return json.loads((out / split / f"{name}.json").read_text())


def windows(split, name):
    return [json.loads(l) for l in (out / split / f"{name}.jsonl").read_text().splitlines() if l]


def split_of(leader):
    if leader is None:
        return "no vehicle ahead within 40 m"
    return "vehicle ahead 15 - 40 m" if leader >= 15 else "vehicle ahead under 15 m"


print(f"Seed 7, on-road preference 4 (as served), modes of 200 draws; {machine}.\n")
for split, title in (("std", "the benchmark's test split (windows that move)"), ("all", "every window of the Berlin run")):
    cv = load(split, "cv")
    cv1 = cv["minADE"]["1"]
    print(f"### Berlin, {title}: {cv['samples']} windows, constant velocity minADE_1 {cv1:.2f}\n")
    print("| model | samples minADE_1 / 5 / 10 | top mode minADE_1 (/ CV) | modes minADE_6, minFDE_6, brier-minFDE_6 | "
          "top-mode ECE (p, best) | OffRoadRate (samples) |")
    print("|---|---|---|---|---|---|")
    for name in ("base", "mixed"):
        s, m = load(split, f"{name}-samples"), load(split, f"{name}-modes")
        top = m["topMode"]["6"]
        print(f"| {name} | {s['minADE']['1']:.2f} / {s['minADE']['5']:.2f} / {s['minADE']['10']:.2f} | "
              f"{m['minADE']['1']:.2f} ({m['minADE']['1'] / cv1:.2f}x) | {m['minADE']['6']:.2f}, {m['minFDE']['6']:.2f}, "
              f"{m['brierMinFDE']['6']:.2f} | {top['ece']:.3f} ({top['probability']:.2f}, {top['best']:.2f}) | "
              f"{s['offRoadRate']:.3f} |")
    cvw = {w["index"]: w["minADE"]["1"] for w in windows(split, "cv")}
    rows = {}
    for name in ("base", "mixed"):
        for w in windows(split, f"{name}-modes"):
            r = rows.setdefault(split_of(w["leader_m"]), {"n": 0, "cv": 0.0, "base": 0.0, "mixed": 0.0})
            if name == "base":
                r["n"] += 1
                r["cv"] += cvw[w["index"]]
            r[name] += w["minADE"]["1"]
    total = sum(r["n"] for r in rows.values())
    print("\n| windows | share | CV minADE_1 | base top mode (/ CV) | mixed top mode (/ CV) |\n|---|---|---|---|---|")
    for key in ("no vehicle ahead within 40 m", "vehicle ahead 15 - 40 m", "vehicle ahead under 15 m"):
        if key in rows:
            r = rows[key]
            print(f"| {key} | {100 * r['n'] / total:.0f} % | {r['cv'] / r['n']:.2f} | {r['base'] / r['n']:.2f} "
                  f"({r['base'] / r['cv']:.2f}x) | {r['mixed'] / r['n']:.2f} ({r['mixed'] / r['cv']:.2f}x) |")
    print()
log = [json.loads(l) for f in ("mixed.mmst.log.jsonl", "mixed-annealed.mmst.log.jsonl")
       for l in (out / f).read_text().splitlines() if l]
print(f"Fine-tune: {len(log)} epochs of {log[-1]['steps']} steps (the last {len(log) - len([1 for f in ['mixed.mmst.log.jsonl'] for l in (out / f).read_text().splitlines() if l])} annealed); "
      "validation minADE_10 by epoch: " + ", ".join(f"{e['val']['minADE']['10']:.3f}" for e in log)
      + f"; {sum(e['seconds'] for e in log) / 60:.1f} training minutes.")
