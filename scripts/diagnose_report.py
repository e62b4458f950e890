#!/usr/bin/env python3
"""The table of scripts/diagnose.sh: one row per variant found in OUT_DIR, in the order given.

Usage: diagnose_report.py OUT_DIR VARIANT...
"""
import json
import os
import sys


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def last_log(path):
    try:
        with open(path) as f:
            lines = [json.loads(line) for line in f if line.strip()]
        return lines[-1] if lines else None
    except (OSError, ValueError):
        return None


def fmt(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def main():
    out, variants = sys.argv[1], sys.argv[2:]
    cv = load(os.path.join(out, "cv.eval.json"))
    cv1 = cv["minADE"]["1"] if cv else None
    print(f"Berlin test windows: {cv['samples'] if cv else '?'}; constant velocity minADE_1 {fmt(cv1)}, "
          f"OffRoadRate {fmt(cv['offRoadRate'] if cv else None, 3)}.")
    print()
    print("| variant | minADE_1 | minADE_5 | minADE_10 | minADE_20 | modes minADE_1 / _5 / _10 | OffRoadRate "
          "(samples / modes) | z fixed minADE_1 | val minADE_10 | KL (nats) | steps | train s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for v in variants:
        e = load(os.path.join(out, f"{v}.eval.json"))
        if not e:
            continue
        m = load(os.path.join(out, f"{v}.modes.json")) or {}
        z = (load(os.path.join(out, f"{v}.zfixed.json")) or {}).get("minADE", {}).get("1")
        log = last_log(os.path.join(out, f"{v}.mmst.log.jsonl")) or {}
        a = e["minADE"]
        ma = m.get("minADE", {})
        val = (log.get("val") or {}).get("minADE", {}).get("10")
        seconds = steps = None
        try:
            with open(os.path.join(out, f"{v}.mmst.log.jsonl")) as f:
                epochs = [json.loads(line) for line in f if line.strip()]
            seconds = sum(e.get("seconds", 0) for e in epochs)
            steps = sum(e.get("steps", 0) for e in epochs)
        except (OSError, ValueError):
            pass
        print(f"| {v} | {fmt(a.get('1'))} | {fmt(a.get('5'))} | {fmt(a.get('10'))} | {fmt(a.get('20'))} | "
              f"{fmt(ma.get('1'))} / {fmt(ma.get('5'))} / {fmt(ma.get('10'))} | "
              f"{fmt(e.get('offRoadRate'), 3)} / {fmt(m.get('offRoadRate'), 3)} | {fmt(z)} | {fmt(val)} | "
              f"{fmt(log.get('kl'), 3)} | {fmt(steps, 0)} | {fmt(seconds, 0)} |")


if __name__ == "__main__":
    main()
