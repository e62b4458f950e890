#!/usr/bin/env python3
"""How dense and how large a SUMO network's junctions are (docs/DIAGNOSIS.md, "Where Berlin's modes
end short"): the lengths of its road lanes (junction to junction: short lanes, close junctions),
of its junctions' internal lanes (a junction's size along its connections) and the areas of its
junctions of three or more incoming lanes (dead ends and internal junctions left out). Walkways and
crossings are left out. Prints a markdown table, a row per network.
Usage: network_stats.py NET_XML [NET_XML...]
"""
import statistics
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def polygon_area(shape):
    pts = [tuple(map(float, p.split(",")[:2])) for p in shape.split()]
    twice = sum(x1 * y2 - x2 * y1 for (x1, y1), (x2, y2) in zip(pts, pts[1:] + pts[:1]))
    return abs(twice) / 2


def quartiles(values):
    q = statistics.quantiles(values, n=4)
    return f"{q[1]:.0f} ({q[0]:.0f} - {q[2]:.0f})"


def stats(path):
    road, internal, areas = [], [], []
    root = ET.parse(path).getroot()
    for edge in root.iter("edge"):
        function = edge.get("function", "")
        if function in ("walkingarea", "crossing"):
            continue
        for lane in edge.iter("lane"):
            if lane.get("allow") == "pedestrian":
                continue
            (internal if function == "internal" else road).append(float(lane.get("length")))
    for j in root.iter("junction"):
        if j.get("type") in ("internal", "dead_end") or not j.get("shape"):
            continue
        if len(j.get("incLanes", "").split()) >= 3 and len(j.get("shape").split()) >= 3:
            areas.append(polygon_area(j.get("shape")))
    return road, internal, areas


def main(paths):
    print("| network | road lanes | their length, median (quartiles), m | internal lanes | their length, median, m | "
          "junctions (3+ incoming lanes) | their area, median (quartiles), m^2 |")
    print("|---|---|---|---|---|---|---|")
    for p in paths:
        road, internal, areas = stats(p)
        print(f"| {Path(p).name} | {len(road)} | {quartiles(road)} | {len(internal)} | {statistics.median(internal):.1f} | "
              f"{len(areas)} | {quartiles(areas)} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
