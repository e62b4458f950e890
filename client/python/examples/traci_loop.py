#!/usr/bin/env python3
"""A SUMO simulation driven from Python over TraCI, every vehicle predicted each step through the
service, scored online against what it then did (minADE_k and constant velocity), as mmst-sim does.

Usage: traci_loop.py --net NET.net.xml --routes ROUTES.xml --target HOST:PORT [--seconds 60] [--k 10]
                     [--modes] [--seed 1] [--sumo sumo] [--json FILE]
Needs SUMO and its Python tools (Debian's sumo, sumo-tools: traci). The map patch of each call is
the network's geometry around the vehicles of that call (lanes, junctions, sidewalks), sent as a
vector patch, with the same layer rules as the project's SUMO map source.
"""
import argparse
import json
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict, deque

import numpy as np

os.environ.setdefault("SUMO_HOME", "/usr/share/sumo")  # SUMO validates its inputs against it
sys.path.append(os.path.join(os.environ["SUMO_HOME"], "tools"))
import traci  # noqa: E402

from mmst_client import Client, Polygon, Polyline, PredictionError, VectorPatch  # noqa: E402

STEP_S = 0.5
HISTORY = 5
FUTURE = 12


def parse_shape(text):
    return [tuple(float(v) for v in p.split(",")[:2]) for p in text.split()]


def read_net(path):
    """(layer, shape, bounding box) of every piece of the network's geometry."""
    shapes = []
    root = ET.parse(path).getroot()
    for edge in root.iter("edge"):
        function = edge.get("function", "")
        for lane in edge.iter("lane"):
            points = parse_shape(lane.get("shape", ""))
            if len(points) < 2:
                continue
            width = float(lane.get("width", 3.2))
            allow = lane.get("allow", "")
            if function == "walkingarea":
                if len(points) >= 3:
                    shapes.append(("walkway", Polygon(points)))
            elif function == "crossing":
                shapes.append(("ped_crossing", Polyline(points, width)))
            elif allow and all(c in ("pedestrian", "bicycle") for c in allow.split()):
                if "pedestrian" in allow:
                    shapes.append(("walkway", Polyline(points, width)))
            else:
                shapes.append(("lane", Polyline(points, width)))
                shapes.append(("drivable_area", Polyline(points, width)))
                if function != "internal":
                    shapes.append(("road_segment", Polyline(points, width)))
    for junction in root.iter("junction"):
        if junction.get("type") == "internal" or not junction.get("shape"):
            continue
        points = parse_shape(junction.get("shape"))
        if len(points) >= 3:
            shapes.append(("drivable_area", Polygon(points)))
            shapes.append(("road_segment", Polygon(points)))
    out = []
    for layer, s in shapes:
        pts = np.asarray(s.exterior if isinstance(s, Polygon) else s.points)
        out.append((layer, s, pts.min(0), pts.max(0)))
    return out


def patch_around(net, centres, radius_m):
    lo = np.min(centres, 0) - radius_m
    hi = np.max(centres, 0) + radius_m
    layers = defaultdict(list)
    for layer, shape, a, b in net:
        if (a <= hi).all() and (b >= lo).all():
            layers[layer].append(shape)
    return VectorPatch(dict(layers))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--net", required=True)
    p.add_argument("--routes", required=True)
    p.add_argument("--target", required=True)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--k", type=int, default=10)
    p.add_argument("--modes", action="store_true")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--max-agents", type=int, default=32, help="vehicles per PredictScene call")
    p.add_argument("--radius", type=float, default=110.0, help="map patch margin around the vehicles, metres")
    p.add_argument("--deadline-s", type=float, default=10.0)
    p.add_argument("--sumo", default="sumo")
    p.add_argument("--json", help="also write the summary here")
    a = p.parse_args()

    net = read_net(a.net)
    client = Client(a.target, deadline_s=a.deadline_s)
    try:
        info = client.model_info()
    except PredictionError as e:
        sys.exit(f"traci_loop: cannot reach the prediction service at {a.target}: {e}")
    max_agents = min(a.max_agents, info.max_agents_per_call or a.max_agents)

    traci.start([a.sumo, "-n", a.net, "-r", a.routes, "--step-length", str(STEP_S), "--no-step-log", "true",
                 "--no-warnings", "true", "--seed", str(a.seed)])
    history = defaultdict(lambda: deque(maxlen=HISTORY))  # vehicle -> (t, x, y, heading)
    track = defaultdict(dict)                              # vehicle -> {step index: (x, y)}
    pending = []  # (vehicle, step index of t, world [k, F, 2], constant velocity [F, 2])
    scores = {"mmst_1": [], "mmst_k": [], "cv": []}
    calls = failures = step = 0
    try:
        while traci.simulation.getTime() < a.seconds and traci.simulation.getMinExpectedNumber() > 0:
            traci.simulationStep()
            step += 1
            t = traci.simulation.getTime()
            ready = {}
            for v in traci.vehicle.getIDList():
                x, y = traci.vehicle.getPosition(v)
                heading = math.radians(90.0 - traci.vehicle.getAngle(v))  # SUMO: degrees clockwise from north
                history[v].append((t, x, y, heading))
                track[v][step] = (x, y)
                if len(history[v]) == HISTORY:
                    ready[v] = np.array(history[v])
            vehicles = sorted(ready)
            for start in range(0, len(vehicles), max_agents):
                chunk = vehicles[start:start + max_agents]
                centres = np.array([ready[v][-1, 1:3] for v in chunk])
                try:
                    answers = client.predict_scene({v: ready[v] for v in chunk}, patch_around(net, centres, a.radius),
                                                   k=a.k, seed=a.seed + step, modes=a.modes)
                except PredictionError as e:
                    failures += 1
                    print(f"traci_loop: t={t:.1f}: {e}", file=sys.stderr)
                    continue
                calls += 1
                for v, answer in zip(chunk, answers):
                    h = ready[v]
                    velocity = (h[-1, 1:3] - h[-2, 1:3]) / STEP_S
                    cv = h[-1, 1:3] + velocity * (STEP_S * np.arange(1, FUTURE + 1))[:, None]
                    pending.append((v, step, answer.world, cv))
            # Score every prediction whose horizon has now been driven.
            still = []
            alive = set(traci.vehicle.getIDList())
            for v, s0, world, cv in pending:
                future = [track[v].get(s0 + i) for i in range(1, FUTURE + 1)]
                if future[-1] is None:
                    if v in alive:
                        still.append((v, s0, world, cv))
                    continue  # left the network before its horizon: not scored
                truth = np.array(future)
                ade = np.linalg.norm(world - truth[None], axis=2).mean(1)  # [k]
                scores["mmst_1"].append(ade[0])
                scores["mmst_k"].append(ade.min())
                scores["cv"].append(np.linalg.norm(cv - truth, axis=1).mean())
            pending = still
    finally:
        traci.close()
        client.close()
    n = len(scores["cv"])
    summary = {"scored": n, "calls": calls, "failed_calls": failures, "k": a.k, "modes": a.modes,
               "minADE_1": float(np.mean(scores["mmst_1"])) if n else None,
               f"minADE_{a.k}": float(np.mean(scores["mmst_k"])) if n else None,
               "cv_ADE": float(np.mean(scores["cv"])) if n else None}
    print(json.dumps(summary))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f)
    return 0 if n and not failures else 1


if __name__ == "__main__":
    sys.exit(main())
