#!/usr/bin/env python3
"""A SUMO network without its sidewalks: every lane that only pedestrians (or bicycles) may use,
and every walking area and crossing, removed; the vehicle lanes, junctions and connections are left
as they are (docs/DIAGNOSIS.md, "Main streets and sidewalks": what a map's sidewalks tell the
model, on the same tracks). The result is a map to rasterise, not a network to simulate: connections still name the
removed lanes' indices.
Usage: strip_sidewalks.py IN.net.xml OUT.net.xml
"""
import sys
import xml.etree.ElementTree as ET


def pedestrian_only(lane):
    allow = lane.get("allow")
    return bool(allow) and set(allow.split()) <= {"pedestrian", "bicycle"}


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__.strip().splitlines()[-1])
    tree = ET.parse(sys.argv[1])
    root = tree.getroot()
    removed = 0
    for edge in list(root.findall("edge")):
        if edge.get("function") in ("walkingarea", "crossing"):
            root.remove(edge)
            removed += 1
            continue
        for lane in list(edge.findall("lane")):
            if pedestrian_only(lane):
                edge.remove(lane)
                removed += 1
        if not edge.findall("lane"):
            root.remove(edge)
    tree.write(sys.argv[2], encoding="UTF-8", xml_declaration=True)
    print(f"{sys.argv[2]}: {removed} sidewalks, walking areas and crossings removed")


if __name__ == "__main__":
    main()
