#!/usr/bin/env python3
"""The report of scripts/shipped-report.sh: tables and the goals, met or not.

Usage: shipped_report.py OUT_DIR MODEL MACHINE
"""
import json
import os
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


def cell(e, k):
    a, f = e["minADE"].get(str(k)), e["minFDE"].get(str(k))
    return "-" if a is None else f"{a:.2f} / {f:.2f}"


def main():
    out, model, machine = sys.argv[1:4]
    samples, modes = load(os.path.join(out, "samples.json")), load(os.path.join(out, "modes.json"))
    served_samples = load(os.path.join(out, "samples-onroad.json"))
    served_modes = load(os.path.join(out, "modes-onroad.json"))
    c = served_samples.get("onroadCandidates", 1)
    large, cv, oracle = load(os.path.join(out, "large-k.json")), load(os.path.join(out, "cv.json")), load(
        os.path.join(out, "oracle.json"))
    cv500 = load(os.path.join(out, "cv-500.json"))
    ks = [1, 5, 10, 20, 50, 100, 200]
    print(f"Model `{model}` on the Berlin test split ({samples['samples']} windows); machine: {machine}. "
          "minADE_k / minFDE_k in metres; seed 7.")
    print()
    print("| model | " + " | ".join(f"k={k}" for k in ks) + " | OffRoadRate |")
    print("|---|" + "---|" * (len(ks) + 1))
    rows = [(f"MMST, samples (as served: on-road {c})", served_samples),
            (f"MMST, modes of 200 draws (as served: on-road {c})", served_modes),
            ("MMST, samples (the model's own draws)", samples),
            ("MMST, modes of 200 draws (the model's own draws)", modes)]
    rows += [("constant velocity", cv), ("physics oracle", oracle)]
    truth = os.path.join(out, "truth.json")
    if os.path.exists(truth):
        rows.append(("ground truth (OffRoadRate's floor)", load(truth)))
    for name, e in rows:
        print(f"| {name} | " + " | ".join(cell(e, k) for k in ks) + f" | {e['offRoadRate']:.3f} |")
    print()
    lk = sorted(int(k) for k in large["minADE"])
    print(f"Large k, first {large['samples']} windows (constant velocity's minADE_1 there: "
          f"{cv500['minADE']['1']:.2f}):")
    print()
    print("| k | " + " | ".join(str(k) for k in lk) + " |")
    print("|---|" + "---|" * len(lk))
    print("| minADE_k | " + " | ".join(f"{large['minADE'][str(k)]:.3f}" for k in lk) + " |")
    print("| minFDE_k | " + " | ".join(f"{large['minFDE'][str(k)]:.3f}" for k in lk) + " |")
    print()
    cv1 = cv["minADE"]["1"]
    falls = all(large["minADE"][str(a)] > large["minADE"][str(b)] for a, b in zip(lk, lk[1:]))
    s, m = served_samples, served_modes
    goals = [
        ("minADE_10 <= 0.5 x constant velocity's minADE_1", s["minADE"]["10"] <= 0.5 * cv1,
         f"{s['minADE']['10']:.2f} = {s['minADE']['10'] / cv1:.2f} x {cv1:.2f}"),
        ("modes' minADE_1 <= 0.9 x constant velocity's", m["minADE"]["1"] <= 0.9 * cv1,
         f"{m['minADE']['1']:.2f} = {m['minADE']['1'] / cv1:.2f} x"),
        ("OffRoadRate <= 0.15 (samples)", s["offRoadRate"] <= 0.15,
         f"{s['offRoadRate']:.3f} (the model's own draws: {samples['offRoadRate']:.3f})"),
        ("OffRoadRate <= 0.15 (modes)", m["offRoadRate"] <= 0.15,
         f"{m['offRoadRate']:.3f} (the model's own draws: {modes['offRoadRate']:.3f})"),
        ("minADE_k falls monotonically with k to 8192 (samples; the model's own draws)", falls,
         " > ".join(f"{large['minADE'][str(k)]:.3f}" for k in lk)),
    ]
    print(f"Goals on the answers as served (on-road preference {c}; the large-k run is of the model's own draws):")
    print()
    print("| goal | met | measured |")
    print("|---|---|---|")
    for name, met, what in goals:
        print(f"| {name} | {'yes' if met else 'NO'} | {what} |")


if __name__ == "__main__":
    main()
