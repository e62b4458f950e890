#!/usr/bin/env python3
"""Where the six modes' error lies (docs/DIAGNOSIS.md, "Where Berlin's error lies").

Reads, for each split, its dataset directory, the per-window lines of six modes and of constant
velocity on it (mmst eval --per-window; scripts/modes-spread-experiment.sh) and the SUMO network
and FCD each of the dataset's inputs came from (its dataset.json), and prints markdown tables:
  1. by the speed at t: the best mode's final error along the truth's travel (a speed profile) and
     across it (a route), and how far the truth went beyond constant velocity;
  2. the free road (no vehicle ahead within 40 m) at 0.5 - 9 m/s, no U-turn, by the next junction
     on the vehicle's lane at t (its type, how far);
  3. by the truth's heading change over the horizon (straight, a turn, a U-turn);
  4. the same free windows, no U-turn, on a road of the same speed limit at t and at t + the horizon.
A window's key is "vehicle@t"; its lane, position and speed come from the FCD.
Usage: error_decomposition_report.py NAME DATASET_DIR MODES_JSONL CV_JSONL [NAME DATASET_DIR MODES_JSONL CV_JSONL...]
"""
import collections
import json
import statistics
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import SPEED_BUCKETS, best_fde_probability, heading_change, read_fcd, speed_bucket, turn_kind  # noqa: E402


def distance_bucket(d):
    for e in (20, 50, 100):
        if d < e:
            return f"< {e}"
    return ">= 100"


def network(path):
    """Lane id -> (speed limit, length, the junction its edge ends at); junction id -> type."""
    lanes, kinds = {}, {}
    root = ET.parse(path).getroot()
    for j in root.iter("junction"):
        kinds[j.get("id")] = j.get("type")
    for e in root.iter("edge"):
        if e.get("function") == "internal":
            continue
        for lane in e.iter("lane"):
            lanes[lane.get("id")] = (float(lane.get("speed")), float(lane.get("length")), e.get("to"))
    return lanes, kinds


def tracks(path):
    """(vehicle, time) -> its TrackPoint (report_lib.read_fcd)."""
    return {(vehicle, round(p.time, 2)): p for vehicle, points in read_fcd(path).items() for p in points}


def windows(data, modes_path, cv_path):
    """Each window of the split with its model and constant-velocity errors and its road."""
    modes = [json.loads(line) for line in open(modes_path)]
    cv = {r["index"]: r for r in map(json.loads, open(cv_path))}
    meta = json.loads((Path(data) / "dataset.json").read_text())
    horizon = meta["window"]["future_steps"] * meta["window"]["step_s"]
    rows, start = [], 0
    for source in meta["inputs"]:
        lanes, kinds = network(source["net"])
        fcd = tracks(source["fcd"])
        for r in modes:
            if not start <= r["index"] < start + source["samples"]:
                continue
            vehicle, t = r["key"].rsplit("@", 1)
            t = round(float(t), 2)
            at, end = fcd.get((vehicle, t)), fcd.get((vehicle, round(t + horizon, 2)))
            road = lanes.get(at.lane) if at else None
            rows.append({
                "speed": r["speed_mps"], "free": r["leader_m"] is None, "fde": r["minFDE"]["6"],
                "brier": r["minFDE"]["6"] + (1 - best_fde_probability(r["modes"]["6"])) ** 2,
                "along": r["finalError"]["6"]["along"], "across": r["finalError"]["6"]["across"],
                "beyond_cv": -cv[r["index"]]["finalError"]["1"]["along"],
                "junction": kinds.get(road[2]) if road else ("inside a junction" if at else None),
                "to_junction": road[1] - at.pos if road else 0.0,
                "limit": round(road[0], 1) if road else None,
                "limit_end": round(lanes[end.lane][0], 1) if end and end.lane in lanes else None,
                "speed_end": end.speed if end else None,
                "turn": turn_kind(heading_change(at.angle, end.angle)) if at and end else None})
        start += source["samples"]
    return rows


def uturn(r):
    return r["turn"] is not None and r["turn"].startswith("U")


def mean(rows, key):
    return statistics.fmean(r[key] for r in rows)


def main():
    args = sys.argv[1:]
    if not args or len(args) % 4:
        sys.exit(__doc__.strip().splitlines()[-1])
    data = {args[i]: windows(*args[i + 1:i + 4]) for i in range(0, len(args), 4)}
    print("The six modes at the fitted spread: the best-FDE mode's final error along (< 0: short) and across the truth's "
          "travel.\n")
    print("| split | speed at t (m/s) | windows | share of the minFDE_6 sum | minFDE_6 | mean along | mean abs along | "
          "mean abs across | truth beyond CV |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, rows in data.items():
        total = sum(r["fde"] for r in rows)
        groups = collections.defaultdict(list)
        for r in rows:
            groups[speed_bucket(r["speed"])].append(r)
        for b in [b for b in SPEED_BUCKETS if b in groups] + ["all"]:
            g = rows if b == "all" else groups[b]
            print(f"| {name} | {b} | {len(g)} | {sum(r['fde'] for r in g) / total:.2f} | {mean(g, 'fde'):.2f} | "
                  f"{mean(g, 'along'):+.2f} | {statistics.fmean(abs(r['along']) for r in g):.2f} | "
                  f"{statistics.fmean(abs(r['across']) for r in g):.2f} | {mean(g, 'beyond_cv'):+.1f} |")
    print("\nBy the truth's heading change over the horizon (from the tracks):\n")
    print("| split | truth | windows | share | share of the minFDE_6 sum | minFDE_6 | brier-minFDE_6 | mean along |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rows in data.items():
        total = sum(r["fde"] for r in rows)
        groups = collections.defaultdict(list)
        for r in rows:
            if r["turn"]:
                groups[r["turn"]].append(r)
        for kind in sorted(groups, key=lambda k: ("straight" not in k, "U-turn" in k)):
            g = groups[kind]
            print(f"| {name} | {kind} | {len(g)} | {len(g) / len(rows):.3f} | {sum(r['fde'] for r in g) / total:.3f} | "
                  f"{mean(g, 'fde'):.2f} | {mean(g, 'brier'):.2f} | {mean(g, 'along'):+.2f} |")
    rank = {"-": 0, "< 20": 1, "< 50": 2, "< 100": 3, ">= 100": 4}
    free_slow_table(data, "by the next junction on the lane at t", ["next junction", "in (m)"],
                    lambda r: (r["junction"], "-" if r["junction"] == "inside a junction" else distance_bucket(r["to_junction"]))
                    if r["junction"] else None,
                    lambda key: (key[0], rank[key[1]]))
    free_slow_table(data, "on a lane of one speed limit at t and at t + the horizon", ["limit (m/s)"],
                    lambda r: (f"{r['limit']:g}",) if r["limit"] is not None and r["limit_end"] is not None
                    and abs(r["limit"] - r["limit_end"]) < 0.05 else None,
                    lambda key: float(key[0]))


def free_slow_table(data, title, columns, key_of, order):
    """The free road (no vehicle ahead within 40 m) at 0.5 - 9 m/s at t, no U-turn, grouped by key_of
    (a tuple of cells, None: left out); groups of 25 windows or more."""
    print(f"\nFree road (no vehicle ahead within 40 m), 0.5 - 9 m/s at t, no U-turn, {title} (groups of 25 windows or "
          "more):\n")
    print("| split | " + " | ".join(columns) + " | windows | speed at t | speed at t + horizon | minFDE_6 | mean along |")
    print("|---|" + "---|" * len(columns) + "---|---|---|---|---|")
    for name, rows in data.items():
        groups = collections.defaultdict(list)
        for r in rows:
            key = key_of(r) if r["free"] and 0.5 <= r["speed"] < 9 and r["speed_end"] is not None and not uturn(r) else None
            if key is not None:
                groups[key].append(r)
        for key in sorted(groups, key=order):
            g = groups[key]
            if len(g) >= 25:
                print(f"| {name} | " + " | ".join(key) + f" | {len(g)} | {mean(g, 'speed'):.1f} | {mean(g, 'speed_end'):.1f} | "
                      f"{mean(g, 'fde'):.2f} | {mean(g, 'along'):+.2f} |")


if __name__ == "__main__":
    main()
