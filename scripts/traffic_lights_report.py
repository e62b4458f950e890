"""Splits evaluated windows by the traffic light ahead of the vehicle at t (the present).

Reads a SUMO network, the simulation's FCD and its traffic-light states (SUMO's SaveTLSStates
output, one state string per light and step), and `mmst eval --per-window` output of the top mode
and six modes (a --k 1,6 --modes run) and of constant velocity (--baseline cv --k 1) over the same
windows. A window's key is `VEHICLE@SECONDS` (the vehicle and the simulation time at t). At t the
vehicle stands on a lane; the light ahead is the one controlling the connection from that lane to
the next edge the vehicle drives onto (its own track says which), if that connection has a light
and the lane's end is within --ahead m. Its state at t ('G'/'g' green; 'y'/'Y' yellow, 'r'/'u' red)
splits the windows. The output is a Markdown table: share, constant velocity and the top mode's
minADE_1, the six modes' minFDE_6 and brier-minFDE_6, the best-FDE mode's probability, and the
share of windows whose vehicle comes to a stop (< 0.5 m/s) in its future (and unannounced:
at 2 m/s or more at t and not 1 m/s slower than 1 s before).

Usage: traffic_lights_report.py NET FCD TLS MODES_JSONL CV_JSONL [--ahead M] [--title T]
"""
import argparse
import math
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import jsonl, read_fcd  # noqa: E402

SPLITS = ("no light ahead", "light ahead, green", "light ahead, yellow or red", "inside a junction")


def read_net(path):
    """Lane lengths and the lights' connections: (from lane, to edge) -> (light, link index)."""
    lengths, links = {}, {}
    for _, el in ET.iterparse(path):
        if el.tag == "lane":
            lengths[el.get("id")] = float(el.get("length"))
        elif el.tag == "connection" and el.get("tl") is not None:
            lane = f"{el.get('from')}_{el.get('fromLane')}"
            links[(lane, el.get("to"))] = (el.get("tl"), int(el.get("linkIndex")))
        if el.tag != "lane":
            el.clear()
    return lengths, links


def read_tls(path):
    """(light, time) -> state string."""
    states = {}
    for _, el in ET.iterparse(path):
        if el.tag == "tlsState":
            states[(el.get("id"), round(float(el.get("time")), 2))] = el.get("state")
        el.clear()
    return states


def edge_of(lane):
    return lane.rsplit("_", 1)[0]


def split_of(key, tracks, lengths, links, states, ahead_m):
    vehicle, seconds = key.rsplit("@", 1)
    now = float(seconds)
    track = tracks[vehicle]
    i = next(j for j, p in enumerate(track) if abs(p.time - now) < 1e-6)
    lane, pos = track[i].lane, track[i].pos
    if lane.startswith(":"):
        return SPLITS[3]
    nxt = next((p.lane for p in track[i + 1:] if not p.lane.startswith(":") and edge_of(p.lane) != edge_of(lane)), None)
    link = links.get((lane, edge_of(nxt))) if nxt else None
    if link is None or lengths[lane] - pos > ahead_m:
        return SPLITS[0]
    light, index = link
    state = states[(light, round(now, 2))][index]
    return SPLITS[1] if state in "Gg" else SPLITS[2]


def stops(key, tracks, horizon_s=6.0):
    """Whether the vehicle comes to a stop in its future, and whether it did so unannounced: at
    speed at t (2 m/s or more) and not slowing (less than 1 m/s slower than 1 s before)."""
    vehicle, seconds = key.rsplit("@", 1)
    now = float(seconds)
    track = tracks[vehicle]
    stopped = any(now < p.time <= now + horizon_s + 1e-6 and p.speed < 0.5 for p in track)
    speed = {round(p.time, 2): p.speed for p in track}
    at_t = speed[round(now, 2)]
    slowing = speed.get(round(now - 1.0, 2), at_t) - at_t >= 1.0
    return stopped, stopped and at_t >= 2.0 and not slowing


def main():
    ap = argparse.ArgumentParser()
    for name in ("net", "fcd", "tls", "modes", "cv"):
        ap.add_argument(name)
    ap.add_argument("--ahead", type=float, default=80.0)
    ap.add_argument("--title", default="windows")
    a = ap.parse_args()
    lengths, links = read_net(a.net)
    tracks, states = read_fcd(a.fcd), read_tls(a.tls)
    cv = {w["key"]: w["minADE"]["1"] for w in jsonl(a.cv)}
    rows = {s: defaultdict(float) for s in SPLITS}
    total = 0
    for w in jsonl(a.modes):
        r = rows[split_of(w["key"], tracks, lengths, links, states, a.ahead)]
        best = w["modes"]["6"]
        p_best = best["p"][best["bestFDE"]]
        r["n"] += 1
        r["cv"] += cv[w["key"]]
        r["top"] += w["minADE"]["1"]
        r["fde6"] += w["minFDE"]["6"]
        r["brier"] += w["minFDE"]["6"] + (1 - p_best) ** 2
        r["p_best"] += p_best
        stopped, unannounced = stops(w["key"], tracks)
        r["stops"] += stopped
        r["unannounced"] += unannounced
        total += 1
    print(f"| {a.title} (light within {a.ahead:g} m) | share | CV minADE_1 | top mode minADE_1 (/ CV) "
          "| minFDE_6 | brier-minFDE_6 (share of its sum) | p of the best-FDE mode | stops in its future (unannounced) |")
    print("|---|---|---|---|---|---|---|---|")
    brier_all = sum(r["brier"] for r in rows.values())
    for s in SPLITS:
        r = rows[s]
        n = r["n"]
        if not n:
            continue
        print(f"| {s} | {100 * n / total:.0f} % ({int(n)}) | {r['cv'] / n:.2f} | {r['top'] / n:.2f} "
              f"({r['top'] / r['cv']:.2f}x) | {r['fde6'] / n:.2f} | {r['brier'] / n:.2f} ({100 * r['brier'] / brier_all:.0f} %) "
              f"| {r['p_best'] / n:.2f} "
              f"| {100 * r['stops'] / n:.0f} % ({100 * r['unannounced'] / n:.0f} %) |")
    if math.isnan(brier_all):
        sys.exit("brier-minFDE_6 is NaN: a window without probabilities?")


if __name__ == "__main__":
    main()
