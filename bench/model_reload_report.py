#!/usr/bin/env python3
"""The report of bench/model_reload.sh: reads OUT_DIR's calls, drops, memory and metrics.
Usage: model_reload_report.py OUT_DIR MACHINE SWAP_WINDOW_S"""
import csv
import json
import re
import sys
from pathlib import Path

out, machine, window = Path(sys.argv[1]), sys.argv[2], float(sys.argv[3])


def calls(name):
    with open(out / f"{name}.csv") as f:
        return [dict(r, start_s=float(r["start_s"]), latency_ms=float(r["latency_ms"])) for r in csv.DictReader(f)]


def p99(values):
    v = sorted(values)
    return v[min(len(v) - 1, int(0.99 * len(v)))] if v else float("nan")


def metric(text, series):
    m = re.search("^" + re.escape(series) + r" (\S+)$", text, re.M)
    return float(m.group(1)) if m else 0.0


def fmt(x, digits=1):
    return f"{x:.{digits}f}"


lines = [f"# Model reload (bench/model_reload.sh)", "", f"Machine: {machine}.", ""]

# 1. Reload under load.
reload = calls("reload")
t0 = float((out / "reload-start.txt").read_text())
drops = []
for row in csv.reader(open(out / "drops.csv")):
    drops.append((row[0], float(row[1]) - t0, row[2]))
failed = [c for c in reload if c["code"] != "OK"]
versions = {}
for c in reload:
    if c["code"] == "OK":
        versions[c["model"]] = versions.get(c["model"], 0) + 1
in_swap = [c["latency_ms"] for c in reload if c["code"] == "OK" and any(d <= c["start_s"] < d + window for _, d, _ in drops)]
outside = [c["latency_ms"] for c in reload if c["code"] == "OK" and not any(d <= c["start_s"] < d + window for _, d, _ in drops)]
metrics = (out / "reload-metrics.txt").read_text()
load_ms = [int(m) for m in re.findall(r"after (\d+) ms of load and warm-up", (out / "reload-server.log").read_text())]
lines += ["## 1. Reload under load", "",
          f"mmst-load for {fmt(max(c['start_s'] for c in reload), 0)} s; a new version dropped in 5 times, then a corrupt one; "
          "the first answer of each new version counted from its drop (the server polls every POLL_S, then loads and warms up).", "",
          "| calls | failed | answered by | p99 in the first "
          f"{fmt(window, 0)} s after a drop | p99 otherwise | ratio |",
          "|---|---|---|---|---|---|",
          f"| {len(reload)} | {len(failed)} | {', '.join(f'{v}: {n}' for v, n in sorted(versions.items()))} | "
          f"{fmt(p99(in_swap))} ms ({len(in_swap)} calls) | {fmt(p99(outside))} ms ({len(outside)} calls) | "
          f"{fmt(p99(in_swap) / p99(outside), 2)}x |", ""]
lines += ["| version | dropped at | first answer after | its load and warm-up (server log) |", "|---|---|---|---|"]
for i, (v, d, kind) in enumerate(drops):
    if kind != "ok":
        continue
    first = [c["start_s"] + c["latency_ms"] / 1000 for c in reload if c["model"] == f"mmst/{v}"]
    lines.append(f"| {v} | {fmt(d)} s | {fmt(min(first) - d, 2) + ' s' if first else 'never'} | "
                 f"{str(load_ms[i + 1]) + ' ms' if i + 1 < len(load_ms) else '-'} |")
corrupt = [d for v, d, kind in drops if kind == "corrupt"]
after = {c["model"] for c in reload if c["code"] == "OK" and corrupt and c["start_s"] > corrupt[0] + window}
failures = metric(metrics, 'mmst_model_load_failures_total{model="mmst"}')
lines += ["", f"Corrupt version 7: refused and counted (mmst_model_load_failures_total = "
          f"{fmt(failures, 0)}); answers after it came from "
          f"{', '.join(sorted(after)) or 'none'}; answers by a version never loaded: "
          f"{sum(n for v, n in versions.items() if v == 'mmst/7')}.", ""]

# 2. Memory.
rss = [(int(a), int(b)) for a, b in csv.reader(open(out / "memory.csv"))]
lines += ["## 2. Memory over load / unload cycles", "",
          "| after cycle | 1 | 5 | 10 | 20 | 20 / 1 |", "|---|---|---|---|---|---|",
          "| RSS (MiB) | " + " | ".join(fmt(dict(rss).get(c, float('nan')) / 1024) for c in (1, 5, 10, 20)) +
          f" | {fmt(dict(rss)[20] / dict(rss)[1], 3)} |", ""]

# 3. Side by side.
pair_metrics = (out / "pair-metrics.txt").read_text()
batch = metric(pair_metrics, "mmst_batch_size_agents_sum") / max(1.0, metric(pair_metrics, "mmst_batch_size_agents_count"))
rows = []
for name in ("mmst", "faithful"):
    pair, alone = calls(f"pair-{name}"), json.loads((out / f"alone-{name}.json").read_text())
    pj = json.loads((out / f"pair-{name}.json").read_text())
    wrong = [c for c in pair if c["code"] == "OK" and c["model"] != f"{name}/1"]
    rows.append(f"| {name} | {pj['ok']} | {len(wrong)} | {pj['requests'] - pj['ok']} | {fmt(pj['rps'])} | "
                f"{fmt(alone['rps'])} | {fmt(pj['latency_ms']['p99'])} ms |")
lines += ["## 3. Two models side by side", "",
          f"Each model its own mmst-load (concurrency as above) for 30 s at once; mean batch size {fmt(batch, 2)} agents.", "",
          "| model | answered | by another model | failed | req/s side by side | req/s alone | p99 side by side |",
          "|---|---|---|---|---|---|---|"] + rows + [""]
print("\n".join(lines))
