#!/usr/bin/env python3
"""What the modes' temperature does to brier-minFDE_k and the top mode's ECE (evaluation/metrics.h), without running the model:
each window's served probabilities (`mmst eval --modes ... --per-window`, at the checkpoint's temperature
T0) are put back to the cluster shares' scale (p^T0, renormalised) and sharpened or flattened to each T
(p_i ∝ share_i^(1/T)); minFDE_k does not depend on T. Prints a markdown table.
Usage: temperature_brier.py --per-window FILE.jsonl --fitted T0 [--k 6] T [T...]
"""
import argparse
import json


def top_mode_ece(tops, buckets=10):
    """(ECE, mean p, share best) of (p, best) pairs over equal-width buckets, as evaluation/metrics.h."""
    n, p, right = [0] * buckets, [0.0] * buckets, [0] * buckets
    for prob, best in tops:
        b = min(buckets - 1, int(prob * buckets))
        n[b] += 1
        p[b] += prob
        right[b] += best
    ece = sum(n[b] / len(tops) * abs(p[b] / n[b] - right[b] / n[b]) for b in range(buckets) if n[b])
    return ece, sum(p) / len(tops), sum(right) / len(tops)


def rescaled(p, fitted, t):
    q = [x ** (fitted / t) if x > 0 else 0.0 for x in p]
    total = sum(q)
    return [x / total for x in q]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-window", required=True)
    ap.add_argument("--fitted", type=float, required=True, help="the temperature the file's probabilities are at")
    ap.add_argument("--k", default="6")
    ap.add_argument("temperatures", type=float, nargs="+")
    a = ap.parse_args()
    rows = [json.loads(line) for line in open(a.per_window)]
    print(f"{a.per_window}: {len(rows)} windows, k = {a.k}\n")
    print(f"| T | brier-minFDE_{a.k} | top-mode ECE (mean p, how often best) |")
    print("|---|---|---|")
    for t in a.temperatures:
        brier, tops = 0.0, []
        for r in rows:
            m = r["modes"][a.k]
            q = rescaled(m["p"], a.fitted, t)
            brier += r["minFDE"][a.k] + (1.0 - q[m["bestFDE"]]) ** 2
            # The first trajectory is the most likely at any T (the order of the shares); "best": by ADE.
            tops.append((q[0], m["bestADE"] == 0))
        ece, mean_p, best = top_mode_ece(tops)
        print(f"| {t:g} | {brier / len(rows):.3f} | {ece:.3f} ({mean_p:.2f}, {best:.2f}) |")


if __name__ == "__main__":
    main()
