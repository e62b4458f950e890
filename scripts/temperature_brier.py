#!/usr/bin/env python3
"""What the modes' temperature does to brier-minFDE_6 and the top mode's ECE (evaluation/metrics.h), without running
the model: each window's served probabilities (`mmst eval --modes ... --per-window`, at the checkpoint's temperature
T0) are put back to the cluster shares' scale and sharpened or flattened to each T (p_i ∝ share_i^(1/T), so p at T0
goes to p^(T0/T), renormalised: modes_report.py's tempered at T / T0); minFDE_6 does not depend on T. Prints a
markdown table.
Usage: temperature_brier.py --per-window FILE.jsonl --fitted T0 T [T...]
"""
import argparse
import sys

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from modes_report import brier, calibration, windows  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-window", required=True)
    ap.add_argument("--fitted", type=float, required=True, help="the temperature the file's probabilities are at")
    ap.add_argument("temperatures", type=float, nargs="+")
    a = ap.parse_args()
    ws = windows(a.per_window)
    print(f"{a.per_window}: {len(ws)} windows, k = 6\n")
    print("| T | brier-minFDE_6 | top-mode ECE (mean p, how often best) |")
    print("|---|---|---|")
    for t in a.temperatures:
        ece, mean_p, best = calibration(ws, t / a.fitted)
        print(f"| {t:g} | {brier(ws, t / a.fitted):.3f} | {ece:.3f} ({mean_p:.2f}, {best:.2f}) |")


if __name__ == "__main__":
    main()
