#!/usr/bin/env python3
"""How often the vehicles of a dataset's simulations go straight, turn or turn around over the
horizon (docs/DIAGNOSIS.md, "Training on with turnarounds").

Reads each dataset's dataset.json (its window: history and future steps, step, stride) and the SUMO
FCD of each of its inputs, and counts the tracks' windows: every stride steps along a vehicle's
track, a point at t with the whole history before it and the whole horizon after it, by its heading
change from t to t + the horizon (report_lib.turn_kind). These are the windows the dataset draws
from, before its own refusals (stationary, jumps), so the shares are the simulations', close to
but not exactly the dataset's. Prints a markdown table, a row per dataset and per group of inputs
(the folder each FCD lies in).
Usage: turn_share.py DATASET_DIR [DATASET_DIR...]
"""
import collections
import json
import sys
from pathlib import Path

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import heading_change, read_fcd, turn_kind  # noqa: E402

KINDS = ("straight (< 45 deg)", "turn (45 - 135 deg)", "U-turn (>= 135 deg)")


def count(fcd, window):
    """Windows of one simulation by turn kind."""
    step, history, future = window["step_s"], window["history_steps"], window["future_steps"]
    stride, tolerance = window["stride_steps"], window.get("tolerance_s", 0.05)
    counts = collections.Counter()
    for points in read_fcd(fcd).values():
        # Runs of points one step apart (a vehicle that leaves and comes back starts a new run).
        run = [points[0]] if points else []
        runs = []
        for p in points[1:]:
            if abs(p.time - run[-1].time - step) <= tolerance:
                run.append(p)
            else:
                runs.append(run)
                run = [p]
        runs.append(run)
        for run in runs:
            for i in range(history - 1, len(run) - future, stride):
                counts[turn_kind(heading_change(run[i].angle, run[i + future].angle))] += 1
    return counts


def main(dirs):
    print("| dataset | inputs from | simulations | windows | " + " | ".join(KINDS) + " |")
    print("|---|---|---|---|" + "---|" * len(KINDS))
    for d in dirs:
        meta = json.loads((Path(d) / "dataset.json").read_text())
        groups = collections.defaultdict(lambda: [0, collections.Counter()])
        for source in meta["inputs"]:
            group = groups[str(Path(source["fcd"]).parent)]
            group[0] += 1
            group[1] += count(source["fcd"], meta["window"])
        total = sum((c for _, c in groups.values()), collections.Counter())
        for name, (n, c) in list(groups.items()) + [("all", (len(meta["inputs"]), total))]:
            windows = sum(c.values())
            shares = " | ".join(f"{c[k] / windows:.3f}" if windows else "-" for k in KINDS)
            print(f"| {Path(d).name} | {name} | {n} | {windows} | {shares} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
