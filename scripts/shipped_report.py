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
    six = os.path.join(out, "modes6-onroad.json")
    if os.path.exists(six):
        m6 = load(six)
        top = m6["topMode"]["6"]
        print(f"Six weighted modes of 200 draws, as served (on-road preference {c}, probabilities at the checkpoint's "
              f"temperature {m6.get('modeTemperature', 1.0):g}): minADE_6 {m6['minADE']['6']:.2f}, minFDE_6 "
              f"{m6['minFDE']['6']:.2f}, brier-minFDE_6 {m6['brierMinFDE']['6']:.2f}; the top mode's ECE "
              f"{top['ece']:.3f} (mean probability {top['probability']:.2f}, the best of the six "
              f"{100 * top['best']:.0f} % of the time).")
        print()
        goals += [("top mode minADE_1 <= 0.75 x constant velocity's", m6["minADE"]["1"] <= 0.75 * cv1,
                   f"{m6['minADE']['1']:.2f} = {m6['minADE']['1'] / cv1:.2f} x"),
                  ("samples' minADE_10 <= 0.4 x constant velocity's", s["minADE"]["10"] <= 0.4 * cv1,
                   f"{s['minADE']['10'] / cv1:.2f} x"),
                  ("top-mode ECE <= 0.05", top["ece"] <= 0.05, f"{top['ece']:.3f}"),
                  ("OffRoadRate <= 0.10 (samples)", s["offRoadRate"] <= 0.10, f"{s['offRoadRate']:.3f}")]
        ref = os.path.join(out, "reference-modes6-onroad.json")
        if os.path.exists(ref):
            r6 = load(ref)
            goals.append(("modes' brier-minFDE_6 <= 0.8 x the model shipped before", m6["brierMinFDE"]["6"] <= 0.8 * r6["brierMinFDE"]["6"],
                          f"{m6['brierMinFDE']['6']:.2f} against {r6['brierMinFDE']['6']:.2f} "
                          f"({m6['brierMinFDE']['6'] / r6['brierMinFDE']['6']:.2f} x)"))
        rows = {}
        cvw = {}
        cvp = os.path.join(out, "cv.jsonl")
        if os.path.exists(cvp):
            for line in open(cvp):
                w = json.loads(line)
                cvw[w["index"]] = w["minADE"]["1"]
            for line in open(os.path.join(out, "modes6-onroad.jsonl")):
                w = json.loads(line)
                lead = w["leader_m"]
                split = "no vehicle ahead within 40 m" if lead is None else (
                    "vehicle ahead 15 - 40 m" if lead >= 15 else "vehicle ahead under 15 m")
                r = rows.setdefault(split, [0, 0.0, 0.0])
                r[0] += 1
                r[1] += w["minADE"]["1"]
                r[2] += cvw[w["index"]]
            n = sum(r[0] for r in rows.values())
            print("The top mode by the vehicle ahead in the lane at t (from the scene's own tracks):")
            print()
            print("| windows | share | top mode minADE_1 | constant velocity minADE_1 | top / CV |")
            print("|---|---|---|---|---|")
            for split in ("no vehicle ahead within 40 m", "vehicle ahead 15 - 40 m", "vehicle ahead under 15 m"):
                if split in rows:
                    k, a, b = rows[split]
                    print(f"| {split} | {100 * k / n:.0f} % | {a / k:.2f} | {b / k:.2f} | {a / b:.2f} x |")
            print()
    print(f"Goals on the answers as served (on-road preference {c}; the large-k run is of the model's own draws):")
    print()
    print("| goal | met | measured |")
    print("|---|---|---|")
    for name, met, what in goals:
        print(f"| {name} | {'yes' if met else 'NO'} | {what} |")


if __name__ == "__main__":
    main()
