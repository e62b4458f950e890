#!/usr/bin/env python3
"""Procedural road networks that look more like real towns than netgenerate's regular grids.

Writes SUMO plain XML (nodes, edges) for netconvert: a jittered, rotated lattice of junctions with
some links dropped, curved roads (quadratic Bezier shapes), arterials with more lanes and higher
speeds than side streets, mixed junction types (traffic lights, priority, right-before-left, all-way
stop) and roundabouts in place of some 3- and 4-way junctions. Everything is drawn from one seed,
so the same arguments give the same network.

Usage: gen_city_net.py --seed S --prefix OUT/name [--nx 7 --ny 6 --spacing 120]
       then: netconvert -n OUT/name.nod.xml -e OUT/name.edg.xml -o OUT/name.net.xml ...
(scripts/make-sumo-benchmark.sh runs both.)
"""
import argparse
import math
import random
from xml.sax.saxutils import quoteattr


def bezier(p0, p1, bend, points=7):
    """Points of a quadratic Bezier from p0 to p1 whose control point is offset sideways by
    `bend` x the chord length (0: straight)."""
    mx, my = (p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    c = (mx - dy * bend, my + dx * bend)
    out = []
    for i in range(points):
        t = i / (points - 1)
        out.append(((1 - t) ** 2 * p0[0] + 2 * (1 - t) * t * c[0] + t ** 2 * p1[0],
                    (1 - t) ** 2 * p0[1] + 2 * (1 - t) * t * c[1] + t ** 2 * p1[1]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--prefix", required=True, help="writes PREFIX.nod.xml and PREFIX.edg.xml")
    ap.add_argument("--nx", type=int, default=7)
    ap.add_argument("--ny", type=int, default=6)
    ap.add_argument("--spacing", type=float, default=120.0, help="mean distance between junctions, m")
    ap.add_argument("--jitter", type=float, default=0.25, help="node jitter, fraction of spacing")
    ap.add_argument("--drop", type=float, default=0.12, help="share of lattice links left out")
    ap.add_argument("--curved", type=float, default=0.4, help="share of roads that bend")
    ap.add_argument("--roundabouts", type=float, default=0.12, help="share of inner junctions made roundabouts")
    ap.add_argument("--junction-weights", default="0.4,0.35,0.15,0.1",
                    help="relative shares of traffic_light, priority, right_before_left, allway_stop among the "
                         "junctions of three or more roads (real cities: most are unsignalised priority junctions)")
    ap.add_argument("--arterial-lanes", default="2,2,3", help="lane counts an arterial is drawn from (uniformly)")
    ap.add_argument("--arterial-speeds", default="13.9,16.7,19.4", help="speed limits (m/s) an arterial is drawn from")
    ap.add_argument("--side-lanes", default="1,1,2", help="lane counts a side street is drawn from")
    ap.add_argument("--side-speeds", default="8.3,11.1,13.9", help="speed limits (m/s) a side street is drawn from")
    a = ap.parse_args()

    def choices(text, kind, name):
        try:
            values = [kind(v) for v in text.split(",")]
        except ValueError:
            ap.error(f"{name}: comma-separated numbers ({text!r})")
        if not values or min(values) <= 0:
            ap.error(f"{name}: every value > 0 ({text!r})")
        return values

    arterial_lanes = choices(a.arterial_lanes, int, "--arterial-lanes")
    arterial_speeds = choices(a.arterial_speeds, float, "--arterial-speeds")
    side_lanes = choices(a.side_lanes, int, "--side-lanes")
    side_speeds = choices(a.side_speeds, float, "--side-speeds")
    rng = random.Random(a.seed)

    angle = rng.uniform(0, math.pi / 2)
    ca, sa = math.cos(angle), math.sin(angle)
    nodes = {}
    for i in range(a.nx):
        for j in range(a.ny):
            x = i * a.spacing + rng.uniform(-a.jitter, a.jitter) * a.spacing
            y = j * a.spacing + rng.uniform(-a.jitter, a.jitter) * a.spacing
            nodes[(i, j)] = (1000 + x * ca - y * sa, 1000 + x * sa + y * ca)
    arterial_rows = {j for j in range(a.ny) if j % 3 == 1}
    arterial_cols = {i for i in range(a.nx) if i % 3 == 1}

    links = []  # (node a, node b, is arterial)
    for (i, j) in nodes:
        for (di, dj) in ((1, 0), (0, 1)):
            other = (i + di, j + dj)
            if other not in nodes:
                continue
            arterial = (dj == 0 and j in arterial_rows) or (di == 0 and i in arterial_cols)
            if not arterial and rng.random() < a.drop:
                continue
            links.append(((i, j), other, arterial))
    # Diagonal shortcuts now and then: junctions with odd angles and five arms.
    for (i, j) in nodes:
        if (i + 1, j + 1) in nodes and rng.random() < 0.06:
            links.append(((i, j), (i + 1, j + 1), False))

    degree = {n: 0 for n in nodes}
    for p, q, _ in links:
        degree[p] += 1
        degree[q] += 1
    inner = [n for n in nodes if 0 < n[0] < a.nx - 1 and 0 < n[1] < a.ny - 1 and degree[n] in (3, 4)]
    roundabout = {n for n in inner if rng.random() < a.roundabouts}

    types = ["traffic_light", "priority", "right_before_left", "allway_stop"]
    weights = [float(w) for w in a.junction_weights.split(",")]
    if len(weights) != len(types) or min(weights) < 0 or sum(weights) <= 0:
        ap.error(f"--junction-weights: {len(types)} shares >= 0, not all 0 ({a.junction_weights!r})")
    out_nodes = []  # (id, x, y, type)
    out_edges = []  # (id, from, to, lanes, speed, priority, shape)

    def nid(n):
        return f"n{n[0]}_{n[1]}"

    for n, (x, y) in nodes.items():
        if n in roundabout:
            continue
        kind = "priority" if degree[n] <= 2 else rng.choices(types, weights)[0]
        out_nodes.append((nid(n), x, y, kind))

    # A roundabout: one ring node per arm, at the arm's direction; the ring runs counter-clockwise.
    arm_node = {}  # (roundabout node, neighbour) -> ring node id
    for n in sorted(roundabout):
        cx, cy = nodes[n]
        radius = rng.uniform(12.0, 20.0)
        arms = []
        for p, q, _ in links:
            if n in (p, q):
                other = q if p == n else p
                ox, oy = nodes[other]
                arms.append((math.atan2(oy - cy, ox - cx), other))
        arms.sort()
        ring = []
        for k, (theta, other) in enumerate(arms):
            rid = f"r{n[0]}_{n[1]}_{k}"
            out_nodes.append((rid, cx + radius * math.cos(theta), cy + radius * math.sin(theta), "priority"))
            arm_node[(n, other)] = rid
            ring.append((rid, theta))
        for k, (rid, theta) in enumerate(ring):
            nxt, theta2 = ring[(k + 1) % len(ring)]
            if theta2 <= theta:
                theta2 += 2 * math.pi
            arc = [(cx + radius * math.cos(theta + (theta2 - theta) * t / 6),
                    cy + radius * math.sin(theta + (theta2 - theta) * t / 6)) for t in range(7)]
            out_edges.append((f"ring_{rid}", rid, nxt, 1, 8.3, 3, arc))

    for p, q, arterial in links:
        pid = arm_node.get((p, q), nid(p))
        qid = arm_node.get((q, p), nid(q))
        pos = {x[0]: (x[1], x[2]) for x in out_nodes if x[0] in (pid, qid)}
        p0, p1 = pos[pid], pos[qid]
        bend = rng.uniform(-0.22, 0.22) if rng.random() < a.curved else 0.0
        shape = bezier(p0, p1, bend)
        if arterial:
            lanes, speed, prio = rng.choice(arterial_lanes), rng.choice(arterial_speeds), 5
        else:
            lanes, speed, prio = rng.choice(side_lanes), rng.choice(side_speeds), 2
        out_edges.append((f"{pid}-{qid}", pid, qid, lanes, speed, prio, shape))
        out_edges.append((f"{qid}-{pid}", qid, pid, lanes, speed, prio, list(reversed(shape))))

    with open(a.prefix + ".nod.xml", "w") as f:
        f.write("<nodes>\n")
        for i, x, y, kind in out_nodes:
            f.write(f'  <node id={quoteattr(i)} x="{x:.2f}" y="{y:.2f}" type="{kind}"/>\n')
        f.write("</nodes>\n")
    with open(a.prefix + ".edg.xml", "w") as f:
        f.write("<edges>\n")
        for i, fr, to, lanes, speed, prio, shape in out_edges:
            pts = " ".join(f"{x:.2f},{y:.2f}" for x, y in shape)
            f.write(f'  <edge id={quoteattr(i)} from={quoteattr(fr)} to={quoteattr(to)} numLanes="{lanes}" '
                    f'speed="{speed}" priority="{prio}" shape="{pts}"/>\n')
        f.write("</edges>\n")


if __name__ == "__main__":
    main()
