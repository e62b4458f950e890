#!/usr/bin/env python3
"""Training curves from `mmst train` logs (FILE.log.jsonl): validation minADE_10 (and minADE_1,
OffRoadRate) by epoch, one line per log, to a PNG.

Usage: plot_training.py OUT.png LABEL=LOG.jsonl[+LOG.jsonl...] [LABEL=...]
(LOG+LOG: one run continued by another, e.g. a fine-tuning run after its pretraining.)
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.strip():
                rows.append(json.loads(line))
    return rows


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    out = sys.argv[1]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for arg in sys.argv[2:]:
        label, path = arg.split("=", 1)
        rows = [r for part in path.split("+") for r in read(part) if r.get("val")]
        steps, total = [], 0
        for r in rows:
            total += r.get("steps", 0)
            steps.append(total)
        for ax, key, k in ((axes[0], "minADE", "10"), (axes[1], "minADE", "1")):
            ax.plot(steps, [r["val"][key][k] for r in rows], marker="o", label=label)
        axes[2].plot(steps, [r["val"]["offRoadRate"] for r in rows], marker="o", label=label)
    for ax, title in zip(axes, ("validation minADE_10 (m)", "validation minADE_1 (m)", "validation OffRoadRate")):
        ax.set_title(title)
        ax.set_xlabel("training steps (batch 64)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
