#!/usr/bin/env python3
"""The modes' spread by the speed at t (docs/DIAGNOSIS.md, finding 40).

Reads OUT/{calib,test}-mean-S.jsonl (mmst eval --per-window of six modes drawn at latent scale S,
for each S; scripts/modes-spread-experiment.sh) and prints, per split and speed bucket, minFDE_6 at each S and the least; then the spread
chosen per bucket on the calib towns applied to Berlin's windows of that bucket, against one
spread for all.
Usage: spread_by_speed_report.py OUT FITTED_S
"""
import collections
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import SPEED_BUCKETS, best_fde_probability, speed_bucket  # noqa: E402


def brier(r):
    return r["minFDE"]["6"] + (1 - best_fde_probability(r["modes"]["6"])) ** 2


def load(out, split):
    runs = {}
    for f in out.glob(f"{split}-mean-*.jsonl"):
        runs[float(f.stem.split("-", 2)[2])] = [json.loads(line) for line in open(f)]
    return dict(sorted(runs.items()))


def main():
    out, fitted = Path(sys.argv[1]), float(sys.argv[2])
    splits = {"calib": load(out, "calib"), "test": load(out, "test")}
    scales = list(splits["calib"])
    print("minFDE_6 of the six modes drawn at z ~ N(0, s^2 I) by the speed at t:\n")
    print("| split | speed at t (m/s) | windows | " + " | ".join(f"s = {s:g}" for s in scales) + " | least at |")
    print("|---|---|---|" + "---|" * len(scales) + "---|")
    choice = {}
    for split, runs in splits.items():
        first = next(iter(runs.values()))
        buckets = collections.defaultdict(list)
        for i, r in enumerate(first):
            buckets[speed_bucket(r["speed_mps"])].append(i)
        for b in [b for b in SPEED_BUCKETS if b in buckets]:
            idx = buckets[b]
            means = {s: statistics.fmean(runs[s][i]["minFDE"]["6"] for i in idx) for s in runs}
            best = min(means, key=means.get)
            if split == "calib":
                choice[b] = best
            print(f"| {'calib towns' if split == 'calib' else 'Berlin'} | {b} | {len(idx)} | "
                  + " | ".join(f"{means[s]:.2f}" for s in runs) + f" | {best:g} |")
    print("\n| split | spread | minFDE_6 | brier-minFDE_6 |")
    print("|---|---|---|---|")
    for split, runs in splits.items():
        first = next(iter(runs.values()))
        picked = [runs[choice.get(speed_bucket(r["speed_mps"]), fitted)][i] for i, r in enumerate(first)]
        for label, rows in ((f"one, s = {fitted:g} (fitted)", runs[fitted]),
                            ("per speed bucket, chosen on the calib towns", picked)):
            print(f"| {'calib towns' if split == 'calib' else 'Berlin'} | {label} | "
                  f"{statistics.fmean(r['minFDE']['6'] for r in rows):.3f} | {statistics.fmean(brier(r) for r in rows):.3f} |")


if __name__ == "__main__":
    main()
