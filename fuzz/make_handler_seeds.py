#!/usr/bin/env python3
"""Writes the hostile bodies of fuzz/corpus/handler_fuzzer: first byte the method (0 predict, 1
scene, 2 model info), then the body. Bytes that do not parse, and messages that parse but break a
rule: a long layer name, control bytes, coordinates that overflow float32 in the agent frame, a
two-point hole, a denormal resolution, a step of 1e200 m, a small scene whose squares would fill
far more pixels than max_render_pixels where its agents read, and one that the map stage draws.

Usage: PYTHONPATH=build/python make_handler_seeds.py OUT_DIR
"""
import os
import sys

from mmst_client import messages as pb


def request():
    r = pb.PredictRequest(k=3, seed=1)
    for i in range(5):
        r.history.poses.add(time_s=0.5 * i, x=4.0 * i, y=0.0, heading=0.0)
    layer = r.map.vector.layers.add(name="drivable_area")
    line = layer.polylines.add(width_m=7.0)
    line.points.add(x=-20.0, y=0.0)
    line.points.add(x=120.0, y=0.0)
    return r


def heavy_scene(squares):
    """Two agents 800 m apart under `squares` squares of 1.1 km: every square fills all the area
    where the agents read (about 1.3e7 pixels)."""
    r = pb.PredictSceneRequest(k=1, seed=1)
    for a in range(2):
        agent = r.agents.add(agent_id=f"heavy{a}")
        for i in range(5):
            agent.poses.add(time_s=0.5 * i, x=800.0 * a + 4.0 * i, y=800.0 * a, heading=0.0)
    layer = r.map.vector.layers.add(name="drivable_area")
    for i in range(squares):
        poly = layer.polygons.add()
        d = 0.01 * i
        for x, y in ((-100 + d, -100), (1000, -100 + d), (1000, 1000), (-100, 1000)):
            poly.exterior.points.add(x=x, y=y)
    return r


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    valid = request().SerializeToString()
    seeds = {
        "raw-random": b"\x00\xff\xff\xff\xff\x07garbage",
        "raw-truncated": b"\x00" + valid[:-7],
        "raw-invalid-utf8": b"\x00\x0a\x04\x0a\x02\xc3\x28",
        "raw-huge-length": b"\x00\x0a\xff\xff\xff\xff\x0f",
        "raw-nested-groups": b"\x01" + b"\xa3\x06" * 3000,
        "raw-model-info-garbage": b"\x02\xff\xff\x07",
    }
    long_name = request()
    long_name.map.vector.layers[0].name = "x" * 20000
    control = request()
    control.map.vector.layers[0].name = "lane\n\x01\x7f'"
    overflow = request()
    for i, p in enumerate(overflow.history.poses):
        p.x = 1.7e308 if i % 2 else -1.7e308
    step = request()
    step.history.poses[4].x = 1e200
    hole = request()
    poly = hole.map.vector.layers[0].polygons.add()
    for x, y in ((0, -5), (50, -5), (50, 5)):
        poly.exterior.points.add(x=x, y=y)
    h = poly.holes.add()
    h.points.add(x=1, y=0)
    h.points.add(x=2, y=0)
    denormal = request()
    denormal.map.raster.resolution_m = 5e-324
    denormal.map.raster.layers.add(name="drivable_area", rows=2, cols=2, data=b"\x01" * 4)
    for name, message in (("long-layer-name", long_name), ("control-bytes", control), ("float32-overflow", overflow),
                          ("huge-step", step), ("two-point-hole", hole), ("denormal-resolution", denormal)):
        seeds[name] = b"\x00" + message.SerializeToString()
    seeds["render-above-limit"] = b"\x01" + heavy_scene(1000).SerializeToString()
    seeds["render-drawn"] = b"\x01" + heavy_scene(10).SerializeToString()
    for name, body in seeds.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(body)
    print(f"make_handler_seeds: wrote {len(seeds)} files to {out}")


if __name__ == "__main__":
    main()
