#!/usr/bin/env python3
"""The report of scripts/modes-experiment.sh: how modes are built and calibrated (markdown on stdout).

Usage: modes_report.py OUT_DIR MODEL MACHINE SEEDS
Every run was scored at T = 1, so each window's mode probabilities are the clusters' shares; a
temperature T makes them share^(1/T), normalised (model/mmst/modes.h), and is fitted here on one
split's windows and applied to Berlin's: by the best mode's likelihood (as `mmst calibrate` fits it,
evaluation/mode_calibration.h) or, for comparison, by least top-mode ECE over the same grid.
"""
import json
import math
import sys

GRID = [0.05 * i for i in range(10, 161)]  # 0.5 .. 8, as mmst calibrate


def records(path):
    """Each window of an `mmst eval --per-window` file: ((six modes' shares, best by ADE, best by
    FDE, minFDE_6), its key, the speed at t)."""
    out = []
    with open(path) as f:
        for line in f:
            w = json.loads(line)
            m = w["modes"]["6"]
            out.append(((m["p"], m["bestADE"], m["bestFDE"], w["minFDE"]["6"]), w["key"], w.get("speed_mps", 0.0)))
    return out


def windows(path):
    return [r for r, _, _ in records(path)]


def tempered(p, t):
    q = [x ** (1 / t) if x > 0 else 0.0 for x in p]
    s = sum(q)
    return [x / s for x in q]


def nll(ws, t):
    return -sum(math.log(max(1e-12, tempered(p, t)[b])) for p, b, _, _ in ws) / len(ws)


def calibration(ws, t):
    """Top-mode ECE over 10 buckets, mean top probability, share of windows whose top mode is best."""
    buckets = {}
    for p, b, _, _ in ws:
        top = tempered(p, t)[0]
        c = buckets.setdefault(min(9, int(top * 10)), [0, 0.0, 0])
        c[0] += 1
        c[1] += top
        c[2] += b == 0
    n = len(ws)
    ece = sum(c[0] / n * abs(c[1] / c[0] - c[2] / c[0]) for c in buckets.values())
    return ece, sum(c[1] for c in buckets.values()) / n, sum(c[2] for c in buckets.values()) / n


def brier(ws, t):
    return sum(fde + (1 - tempered(p, t)[bf]) ** 2 for p, _, bf, fde in ws) / len(ws)


def fit(ws, by):
    score = (lambda t: nll(ws, t)) if by == "likelihood" else (lambda t: calibration(ws, t)[0])
    return min(GRID, key=lambda t: (score(t), t))


def still_by_key(every, moving):
    """The windows of `every` that `moving` (the same run with windows that move < 0.5 m refused,
    in the same order) lacks: those that stand for all 8.5 s."""
    keys, j, still = [k for _, k, _ in moving], 0, []
    for rec, key, _ in every:
        if j < len(keys) and keys[j] == key:
            j += 1
            still.append(False)
        else:
            still.append(True)
    return still


def two_temperatures(groups, ts):
    """Top-mode ECE over windows in several groups, each at its own temperature."""
    merged = []
    for ws, t in zip(groups, ts):
        merged += [(tempered(p, t), b, bf, fde) for p, b, bf, fde in ws]
    return calibration(merged, 1.0)[0]


def every_window_section(out):
    cal_every, cal = records(f"{out}/calib-every-median-r1-s7.jsonl"), records(f"{out}/calib-median-r1-s7.jsonl")
    ber_every, ber = records(f"{out}/test-every-median-r1-s7.jsonl"), records(f"{out}/test-median-r1-s7.jsonl")
    plain = lambda ws: [r for r, _, _ in ws]
    t_move, t_every = fit(plain(cal), "likelihood"), fit(plain(cal_every), "likelihood")
    print("\nEvery window kept (queued and standing cars in): the calib towns and Berlin (seed 7), one temperature or two:\n")
    print("| temperature | fitted on the towns' | Berlin every window ECE | Berlin windows that move ECE |")
    print("|---|---|---|---|")
    for name, t in (("one", t_move), ("one", t_every)):
        src = "windows that move" if t == t_move else "every window"
        print(f"| {name}, T = {t:.2f} | {src} | {calibration(plain(ber_every), t)[0]:.4f} | {calibration(plain(ber), t)[0]:.4f} |")
    for bound in (0.1, 0.5, 2.0):
        split = lambda ws: ([r for r, _, v in ws if v < bound], [r for r, _, v in ws if v >= bound])
        cs, cm = split(cal_every)
        ts = (fit(cs, "likelihood"), fit(cm, "likelihood"))
        print(f"| two by the speed at t (< {bound} m/s: {ts[0]:.2f}, else {ts[1]:.2f}) | every window | "
              f"{two_temperatures(split(ber_every), ts):.4f} | {two_temperatures(split(ber), ts):.4f} |")
    # The split no answer can see: windows that stand for all 8.5 s (history and future).
    cs_mask, bs_mask = still_by_key(cal_every, cal), still_by_key(ber_every, ber)
    cs = [r for (r, _, _), s in zip(cal_every, cs_mask) if s]
    ts = (fit(cs, "likelihood"), t_move)
    bs = [r for (r, _, _), s in zip(ber_every, bs_mask) if s]
    bm = [r for (r, _, _), s in zip(ber_every, bs_mask) if not s]
    best = sum(b == 0 for _, b, _, _ in bs) / max(1, len(bs))
    print(f"| two by standing all 8.5 s (uses the future: {ts[0]:.2f}, else {ts[1]:.2f}) | every window | "
          f"{two_temperatures([bs, bm], ts):.4f} | {calibration(plain(ber), t_move)[0]:.4f} |")
    print(f"\nOn Berlin's {len(bs)} windows that stand for all 8.5 s the top mode is the best of the six {100 * best:.1f} % of the time.")


def main():
    out, model, machine, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split()
    load = lambda name: json.load(open(f"{out}/{name}.json"))
    cv = load("cv")["minADE"]["1"]
    print(f"Model `{model}`; as served (on-road preference 4, 200 draws, fp32 generator), mode probabilities scored at T = 1; machine: {machine}.\n")
    print("| split | variant | one mode minADE_1 / minFDE_1 | six modes minADE_6 / minFDE_6 | brier-minFDE_6 at T = 1 |")
    print("|---|---|---|---|---|")
    for split in ("val", "calib", "test"):
        for v in ("mean-r1", "median-r1", "median-r5"):
            j = load(f"{split}-{v}-s7")
            one = f"{j['minADE']['1']:.3f} / {j['minFDE']['1']:.2f}"
            if split == "test":
                one += f" ({j['minADE']['1'] / cv:.3f} x CV)"
            print(f"| {split} | {v} | {one} | {j['minADE']['6']:.3f} / {j['minFDE']['6']:.3f} | {j['brierMinFDE']['6']:.3f} |")
    print(f"\nBerlin's constant velocity minADE_1: {cv:.2f}. mean / median: one mode as the draws' mean or point-wise "
          "geometric median; r1 / r5: the six modes from one k-means++ seeding or the tightest of five.\n")
    print("The temperature fitted on one split (seed 7) and applied to Berlin's modes, each seed:\n")
    print("| variant | fitted on | by | T | Berlin top-mode ECE (seeds " + ", ".join(seeds) + ") | mean p / share best | brier-minFDE_6 |")
    print("|---|---|---|---|---|---|---|")
    for v in ("median-r1", "median-r5"):
        berlin = {s: windows(f"{out}/test-{v}-s{s}.jsonl") for s in seeds}
        rows = [("-", "-", 1.0)]
        for split in ("val", "calib"):
            ws = windows(f"{out}/{split}-{v}-s7.jsonl")
            for by in ("likelihood", "ECE"):
                rows.append((split, by, fit(ws, by)))
        for split, by, t in rows:
            cal = [calibration(berlin[s], t) for s in seeds]
            eces = ", ".join(f"{c[0]:.4f}" for c in cal)
            mean_p = sum(c[1] for c in cal) / len(cal)
            best = sum(c[2] for c in cal) / len(cal)
            b = sum(brier(berlin[s], t) for s in seeds) / len(seeds)
            print(f"| {v} | {split} | {by} | {t:.2f} | {eces} | {mean_p:.3f} / {best:.3f} | {b:.3f} |")
    # How much of an ECE difference is the windows' luck: the shipped builder at the calib split's
    # likelihood T, ECE over 200 bootstrap resamples of Berlin's windows (seed 7's draws).
    import random
    t = fit(windows(f"{out}/calib-median-r1-s7.jsonl"), "likelihood")
    ws, rng, eces = windows(f"{out}/test-median-r1-s7.jsonl"), random.Random(1), []
    for _ in range(200):
        eces.append(calibration([ws[rng.randrange(len(ws))] for _ in ws], t)[0])
    eces.sort()
    print(f"\nBerlin's top-mode ECE at T = {t:.2f} (median, one seeding, seed 7) over 200 bootstrap resamples of its "
          f"{len(ws)} windows: median {eces[100]:.4f}, 90 % between {eces[10]:.4f} and {eces[189]:.4f}.")
    import os
    if os.path.exists(f"{out}/test-every-median-r1-s7.jsonl"):
        every_window_section(out)


if __name__ == "__main__":
    main()
