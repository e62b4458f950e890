"""What the experiment reports share: reading `mmst eval`'s JSON (`--json`) and per-window JSONL
(`--per-window`), the cells their tables have in common, the windows split by the vehicle ahead in
the lane at t (`leader_m` of a window: a neighbour within 40 m ahead, 1.75 m sideways, heading
within 45 degrees) and by the speed at t (`speed_mps`), and a SUMO simulation's tracks (its FCD),
which a window's key (`VEHICLE@SECONDS`) names."""
import gzip
import json
import xml.etree.ElementTree as ET
from collections import defaultdict, namedtuple
from pathlib import Path

LEADER_SPLITS = ("no vehicle ahead within 40 m", "vehicle ahead 15 - 40 m", "vehicle ahead under 15 m")
SPEED_EDGES = (0.5, 3, 6, 9, 12, 15)  # m/s
SPEED_BUCKETS = tuple(f"{lo:g} - {hi:g}" for lo, hi in zip((0,) + SPEED_EDGES, SPEED_EDGES)) + (f">= {SPEED_EDGES[-1]:g}",)
TrackPoint = namedtuple("TrackPoint", "time lane pos speed angle")


def jsonl(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line]


def load(folder, name):
    return json.loads((Path(folder) / f"{name}.json").read_text())


def windows(folder, name):
    return jsonl(Path(folder) / f"{name}.jsonl")


def speed_bucket(speed):
    """The window's SPEED_BUCKETS label by its speed at t."""
    return SPEED_BUCKETS[sum(speed >= e for e in SPEED_EDGES)]


def best_fde_probability(modes):
    """The probability of a window's best-FDE mode (`modes` of one k), normalised over the k: the
    p of brier-minFDE."""
    return modes["p"][modes["bestFDE"]] / sum(modes["p"])


def turn_kind(degrees):
    """A heading change over the horizon, in degrees (0 - 180), named."""
    return "U-turn (>= 135 deg)" if degrees >= 135 else "turn (45 - 135 deg)" if degrees >= 45 else "straight (< 45 deg)"


def heading_change(a, b):
    """The absolute change from SUMO angle a to b, degrees (0 - 180)."""
    return abs((b - a + 180) % 360 - 180)


def read_fcd(path):
    """A SUMO FCD output (gzip or plain): vehicle -> its TrackPoints in time order."""
    tracks = defaultdict(list)
    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "rb") as f:
        time = None
        for event, el in ET.iterparse(f, events=("start", "end")):
            if event == "start" and el.tag == "timestep":
                time = float(el.get("time"))
            elif event == "end" and el.tag == "vehicle":
                tracks[el.get("id")].append(TrackPoint(time, el.get("lane"), float(el.get("pos")),
                                                       float(el.get("speed")), float(el.get("angle"))))
                el.clear()
            elif event == "end" and el.tag == "timestep":
                el.clear()
    return tracks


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


def paired_difference(a, b, k="6", metric="minFDE"):
    """The mean per-window difference in `metric`_k (minFDE or minADE) of two per-window files of the
    same windows (b - a) and its standard error."""
    first = {w["index"]: w[metric][k] for w in jsonl(a)}
    d = [w[metric][k] - first[w["index"]] for w in jsonl(b)]
    mean = sum(d) / len(d)
    return mean, (sum((x - mean) ** 2 for x in d) / (len(d) - 1) / len(d)) ** 0.5


def paired_against(scores, splits, control, arm):
    """A line: ARM's paired minFDE_6 difference from CONTROL (both SCORES/SPLIT-NAME-modes.jsonl) on
    each (split, title) of SPLITS."""
    return f"{arm} against {control} (the same budget), paired minFDE_6: " + "; ".join(
        "%s %+.3f +- %.3f" % ((split,) + paired_difference(Path(scores) / f"{split}-{control}-modes.jsonl",
                                                           Path(scores) / f"{split}-{arm}-modes.jsonl"))
        for split, _ in splits)


def served_arms_table(scores, splits, arms, reference=None):
    """The experiments' table of arms scored as served: for each (split, title) and arm with
    SCORES/SPLIT-ARM-samples.json and -modes.json (and SPLIT-cv.json), the fitted spread and
    temperature, samples, the one mode against constant velocity, six modes and OffRoadRate; with
    REFERENCE (an arm), each other arm's paired minFDE_6 difference from it (its -modes.jsonl)."""
    scores = Path(scores)
    paired = " paired minFDE_6 |" if reference else ""
    print(f"| split | model | s, T | samples minADE_1 / 5 / 10 | one mode minADE_1 (x CV) | minADE_6 | minFDE_6 |{paired} "
          "brier-minFDE_6 | top-mode ECE | OffRoadRate |")
    print("|---|---|---|---|---|---|---|" + ("---|" if reference else "") + "---|---|---|")
    for split, title in splits:
        cv = load(scores, f"{split}-cv")["minADE"]["1"]
        for arm in arms:
            if not (scores / f"{split}-{arm}-modes.json").exists():
                continue
            s, m = load(scores, f"{split}-{arm}-samples"), load(scores, f"{split}-{arm}-modes")
            cell = ""
            if reference and arm == reference:
                cell = " - |"
            elif reference:
                mean, se = paired_difference(scores / f"{split}-{reference}-modes.jsonl", scores / f"{split}-{arm}-modes.jsonl")
                cell = f" {mean:+.3f} +- {se:.3f} |"
            print(f"| {title} | {arm} | {m['latentScale']:g}, {m['modeTemperature']:.2f} | {samples_cell(s)} | "
                  f"{m['minADE']['1']:.2f} ({m['minADE']['1'] / cv:.2f}x) | {m['minADE']['6']:.3f} | "
                  f"{m['minFDE']['6']:.3f} |{cell} {m['brierMinFDE']['6']:.3f} | {m['topMode']['6']['ece']:.3f} | "
                  f"{s['offRoadRate']:.3f} |")
