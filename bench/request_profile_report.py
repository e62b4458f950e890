#!/usr/bin/env python3
"""The per-request profile of bench/request_profile.sh: for each concurrency, a request's mean
time as the caller sees it (concurrency / requests per second, closed loop), its queue wait, and
each stage's work per request (a batch's stage time over the requests in it), as a share of the
caller's time and of the server's CPU time per request; then the FLOP/s the model computed on
that path (FLOPs from the layer shapes, model/mmst/flops.h, and the draws the server counted)
against the same machine's 2-thread sgemm.

Usage: request_profile_report.py OUT_DIR K CONCURRENCY...
"""
import json
import os
import re
import sys

WORKER = ["features", "encode", "generator", "answer", "response"]  # on the pinned model worker


def series(text, name):
    """{labels string: value} of one metric's samples."""
    out = {}
    for line in text.splitlines():
        if line.startswith(name):
            m = re.match(re.escape(name) + r"(\{[^}]*\})?\s+(\S+)", line)
            if m:
                out[m.group(1) or ""] = float(m.group(2))
    return out


def total(text, name, match=""):
    return sum(v for labels, v in series(text, name).items() if match in labels)


def main():
    out, k, levels = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    flops = json.load(open(f"{out}/model.json"))["flops_per_agent"]
    sgemm = [b for b in json.load(open(f"{out}/sgemm.json"))["benchmarks"] if b.get("aggregate_name") == "median"]
    sgemm_flops = sgemm[0]["FLOP/s"] if sgemm and "FLOP/s" in sgemm[0] else None
    info = ""
    if os.path.exists(f"{out}/info.json"):
        try:
            i = json.load(open(f"{out}/info.json"))
            info = f"; generator {i.get('generator_precision', 'fp32')}, on-road candidates {i.get('onroad_candidates', 1)}"
        except ValueError:
            pass
    print(f"{os.cpu_count()} CPUs; k = {k}, one agent a request{info} (reports in {out})")
    for c in levels:
        before = open(f"{out}/before-c{c}.metrics").read()
        after = open(f"{out}/after-c{c}.metrics").read()
        cpu = json.load(open(f"{out}/after-c{c}.json"))["cpu_s"] - json.load(open(f"{out}/before-c{c}.json"))["cpu_s"]
        load = json.load(open(f"{out}/load-c{c}.json"))
        delta = lambda name, match="": total(after, name, match) - total(before, name, match)
        requests = delta("mmst_requests_total", 'code="OK",method="PredictTrajectories"')
        seconds = load["seconds"]
        rps = requests / seconds
        caller_ms = int(c) / load["rps"] * 1e3
        cpu_ms = cpu / requests * 1e3
        busy = delta("mmst_worker_busy_seconds_total") / requests * 1e3
        print(f"\nconcurrency {c}: {rps:.0f} requests/s, caller's mean {caller_ms:.2f} ms (p50 "
              f"{load['latency_ms']['p50']:.2f}, p99 {load['latency_ms']['p99']:.2f}); the server's CPU {cpu_ms:.2f} ms a "
              f"request, its workers busy {busy:.2f} ms a request (wall time, the load tester sharing the cores)")
        print("| part | ms a request | share of the caller's time | share of the worker's time |")
        print("|---|---|---|---|")
        ms = lambda stage: delta("mmst_stage_duration_seconds_sum", f'stage="{stage}"') / requests * 1e3
        wait = delta("mmst_queue_wait_seconds_sum") / requests * 1e3
        batch = ms("batch")  # from its batch's start to its answer: the batch's work as this request waits it out
        worker = {s: ms(s) for s in WORKER}
        worker_ms = sum(worker.values())
        handler = {s: ms(s) for s in ("decode", "render")}
        rest = caller_ms - sum(handler.values()) - wait - batch - worker["response"]
        rows = [(s, v, None) for s, v in handler.items()] + [("queue wait", wait, None)]
        rows += [(f"in its batch (the batch's {s}, this request's share of the work)", v, v / worker_ms) for s, v in worker.items()
                 if s != "response"]
        rows += [("in its batch, waiting for the rest of the batch", batch - sum(v for s, v in worker.items() if s != "response"), None)]
        rows += [("response (the answer encoded, on the worker)", worker["response"], worker["response"] / worker_ms)]
        rows += [("gRPC and threads (the caller's time less the above)", rest, None)]
        for name, v, share in rows:
            print(f"| {name} | {v:.3f} | {v / caller_ms:.1%} | {'-' if share is None else f'{share:.1%}'} |")
        draws = delta("mmst_trajectories_sampled_total")
        agents = delta("mmst_agents_predicted_total") or requests
        model_flops = agents * (flops["encode"] + flops["generator_context"]) + draws * flops["generator_per_sample_with_context"]
        line = (f"draws decoded per agent {draws / agents:.1f} (of up to {4 * k}); model FLOP/s on the served path "
                f"{model_flops / seconds / 1e9:.1f} G")
        if sgemm_flops:
            line += f" = {model_flops / seconds / sgemm_flops:.1%} of the 2-thread sgemm ({sgemm_flops / 1e9:.0f} G)"
        print(line)


if __name__ == "__main__":
    main()
