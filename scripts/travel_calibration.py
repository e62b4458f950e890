#!/usr/bin/env python3
"""Whether the model's draws travel as far as the vehicles do (docs/DIAGNOSIS.md, "Main streets and sidewalks").

`mmst eval --per-window` writes, for each window, `drawsShorter`: the share of the draws an answer
is built from that travel less far over the horizon than the truth (evaluation::ShareShorter, a
probability integral transform of the travelled distance). Draws whose speeds follow the futures'
give a share spread evenly over [0, 1]: a mean of 0.5 and a fifth of the windows in each fifth of
[0, 1]. A mean above 0.5 and many windows in the top fifth (the truth beyond 80 % of the draws) say
the draws are too slow; below, too fast.

For each split, by the speed at t and, with its SUMO inputs (the dataset's dataset.json names each
input's network and FCD; the window's key, VEHICLE@SECONDS, finds its lane at t), by the lane's road
at t: its vehicle lanes and speed limit. Windows below 3 m/s at t are left out of the second table
(a standing car's share is mostly whether it leaves).
Usage: travel_calibration.py [--min-windows N] LABEL=DATASET_DIR=PER_WINDOW_JSONL ...
Prints markdown tables.
"""
import argparse
import json
import statistics
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import SPEED_BUCKETS, jsonl, read_fcd, speed_bucket  # noqa: E402


def roads(net):
    """Lane id -> (the vehicle lanes of its edge, its speed limit), for the normal edges of `net`."""
    out = {}
    for edge in ET.parse(net).getroot().iter("edge"):
        if edge.get("function") == "internal":
            continue
        lanes = list(edge.iter("lane"))
        vehicle = [lane for lane in lanes
                   if not (lane.get("allow") and set(lane.get("allow").split()) <= {"pedestrian", "bicycle"})]
        for lane in vehicle:
            out[lane.get("id")] = (len(vehicle), round(float(lane.get("speed")), 1))
    return out


def road_of_windows(dataset, lines):
    """Window index -> (vehicle lanes, speed limit) of its lane at t, where its input is a SUMO one."""
    meta = json.loads((Path(dataset) / "dataset.json").read_text())
    out, start = {}, 0
    for source in meta.get("inputs", []):
        if "net" not in source or "fcd" not in source:
            start += source.get("samples", 0)
            continue
        for path in (source["net"], source["fcd"]):
            if not Path(path).is_file():
                sys.exit(f"{dataset}/dataset.json: its input {path} is not there (relative paths are the builder's working directory's)")
        lanes = roads(source["net"])
        at = {(vehicle, round(p.time, 2)): p.lane for vehicle, points in read_fcd(source["fcd"]).items() for p in points}
        for line in lines:
            if start <= line["index"] < start + source["samples"]:
                vehicle, t = line["key"].rsplit("@", 1)
                lane = at.get((vehicle, round(float(t), 2)))
                if lane in lanes:
                    out[line["index"]] = lanes[lane]
        start += source["samples"]
    return out


def cells(group):
    shares = [w["drawsShorter"] for w in group]
    fifths = [sum(1 for s in shares if min(int(s * 5), 4) == b) / len(shares) for b in range(5)]
    return (f"{len(group):,} | {statistics.fmean(shares):.2f} | " + " / ".join(f"{f:.2f}" for f in fifths) +
            f" | {statistics.fmean(w['travel_m'] for w in group):.1f} | {statistics.fmean(w['minFDE']['6'] for w in group):.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("splits", nargs="+", metavar="LABEL=DATASET_DIR=PER_WINDOW_JSONL")
    ap.add_argument("--min-windows", type=int, default=100, help="roads with fewer windows are left out")
    a = ap.parse_args()
    splits = []
    for arg in a.splits:
        parts = arg.split("=")
        if len(parts) != 3:
            ap.error(f"{arg!r}: LABEL=DATASET_DIR=PER_WINDOW_JSONL")
        lines = jsonl(parts[2])
        if lines and "drawsShorter" not in lines[0]:
            sys.exit(f"{parts[2]}: no drawsShorter (written by an older mmst eval --per-window)")
        splits.append((parts[0], parts[1], lines))
    head = "| windows | mean share shorter | windows by fifth of the share (0 - 0.2 / ... / 0.8 - 1) | truth travels (m) | minFDE_6 |"
    print("By the speed at t:\n")
    print("| split | speed at t (m/s) " + head)
    print("|---|---|---|---|---|---|---|")
    for label, _, lines in splits:
        groups = defaultdict(list)
        for w in lines:
            groups[speed_bucket(w["speed_mps"])].append(w)
        for b in [b for b in SPEED_BUCKETS if b in groups]:
            print(f"| {label} | {b} | {cells(groups[b])} |")
    print("\nMoving at t (>= 3 m/s), by the road of its lane at t:\n")
    print("| split | vehicle lanes, limit (m/s) " + head)
    print("|---|---|---|---|---|---|---|")
    for label, dataset, lines in splits:
        road = road_of_windows(dataset, lines)
        groups = defaultdict(list)
        for w in lines:
            if w["speed_mps"] >= 3 and w["index"] in road:
                groups[road[w["index"]]].append(w)
        for key in sorted(groups, key=lambda k: -len(groups[k])):
            if len(groups[key]) >= a.min_windows:
                print(f"| {label} | {key[0]}, {key[1]:g} | {cells(groups[key])} |")


if __name__ == "__main__":
    main()
