"""What the experiment reports share: reading `mmst eval`'s JSON (`--json`) and per-window JSONL
(`--per-window`), the cells their tables have in common, and the windows split by the vehicle
ahead in the lane at t (`leader_m` of a window: a neighbour within 40 m ahead, 1.75 m sideways,
heading within 45 degrees)."""
import json
from pathlib import Path

LEADER_SPLITS = ("no vehicle ahead within 40 m", "vehicle ahead 15 - 40 m", "vehicle ahead under 15 m")


def jsonl(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line]


def load(folder, name):
    return json.loads((Path(folder) / f"{name}.json").read_text())


def windows(folder, name):
    return jsonl(Path(folder) / f"{name}.jsonl")


def split_of(leader):
    if leader is None:
        return LEADER_SPLITS[0]
    return LEADER_SPLITS[1] if leader >= 15 else LEADER_SPLITS[2]


def samples_cell(s):
    """Samples' minADE_1 / 5 / 10."""
    return f"{s['minADE']['1']:.2f} / {s['minADE']['5']:.2f} / {s['minADE']['10']:.2f}"


def modes_cell(m):
    """Six modes' minADE_6, minFDE_6, brier-minFDE_6."""
    return f"{m['minADE']['6']:.2f}, {m['minFDE']['6']:.2f}, {m['brierMinFDE']['6']:.2f}"


def ece_cell(m):
    """The top mode's ECE over six modes (its mean probability, how often it is the best)."""
    top = m["topMode"]["6"]
    return f"{top['ece']:.3f} ({top['probability']:.2f}, {top['best']:.2f})"


def top_mode_by_leader(folder, names):
    """Per leader split: the windows (n), constant velocity's minADE_1 summed over them (cv) and each
    named model's top mode minADE_1 summed (NAME-modes.jsonl beside cv.jsonl in folder)."""
    cvw = {w["index"]: w["minADE"]["1"] for w in windows(folder, "cv")}
    rows = {}
    for i, name in enumerate(names):
        for w in windows(folder, f"{name}-modes"):
            r = rows.setdefault(split_of(w["leader_m"]), {"n": 0, "cv": 0.0, **{a: 0.0 for a in names}})
            if i == 0:
                r["n"] += 1
                r["cv"] += cvw[w["index"]]
            r[name] += w["minADE"]["1"]
    return rows
