#!/usr/bin/env python3
"""One prediction through the Python client, printed as protobuf JSON (as `mmst-client predict`).

Usage: predict.py --target HOST:PORT [--request FILE.json] [--k K] [--seed S] [--modes] [--draws N]
Without --request it sends a car driving straight along +x at 10 m/s on a straight two-lane road.
"""
import argparse
import json
import sys

import numpy as np
from google.protobuf import json_format

import mmst_client
from mmst_client import Client, Polyline, PredictionError, VectorPatch


def straight_road_request():
    track = np.array([[100.0 + 0.5 * i, 5.0 * i, 0.0, 0.0] for i in range(5)])  # t, x, y, heading
    road = [(-20.0, 0.0), (140.0, 0.0)]
    patch = VectorPatch({
        "drivable_area": [Polyline(road, 7.0)],
        "road_segment": [Polyline(road, 7.0)],
        "lane": [Polyline([(-20.0, -1.75), (140.0, -1.75)], 3.5), Polyline([(-20.0, 1.75), (140.0, 1.75)], 3.5)],
        "walkway": [Polyline([(-20.0, 5.5), (140.0, 5.5)], 3.0)],
    })
    request = mmst_client.messages.PredictRequest(k=3)
    request.history.CopyFrom(mmst_client.history_from_array(track, agent_id="car-42"))
    request.map.CopyFrom(patch.to_proto())
    return request


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--target", required=True)
    p.add_argument("--request", help="a PredictRequest as protobuf JSON (client/examples/request.json)")
    p.add_argument("--k", type=int, help="trajectories (default: the request's, or 3)")
    p.add_argument("--seed", type=int)
    p.add_argument("--modes", action="store_true", help="k weighted modes instead of k samples")
    p.add_argument("--draws", type=int, help="with --modes: samples to cluster (default: the server's)")
    p.add_argument("--deadline-s", type=float, default=5.0)
    a = p.parse_args()
    if a.request:
        with open(a.request) as f:
            request = json_format.Parse(f.read(), mmst_client.messages.PredictRequest())
    else:
        request = straight_road_request()
    if a.k is not None:
        request.k = a.k
    if a.seed is not None:
        request.seed = a.seed
    if a.modes:
        request.output = mmst_client.messages.OUTPUT_MODES
    if a.draws is not None:
        request.draws = a.draws
    with Client(a.target, deadline_s=a.deadline_s) as client:
        try:
            response = client.predict_raw(request)
        except PredictionError as e:
            print(f"predict.py: {e}", file=sys.stderr)
            return 1
    print(json_format.MessageToJson(response, preserving_proto_field_name=True, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
