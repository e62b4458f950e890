#!/usr/bin/env python3
"""Writes docs/RESULTS.md (to stdout) from the JSON files scripts/results.sh produced. Every figure
comes from those files; nothing is typed in by hand."""
import json
import sys
from pathlib import Path

work = Path(sys.argv[1])
ev = work / "eval"
timing = json.loads((work / "timing.json").read_text())
rows = [json.loads((ev / f).read_text()) for f in ("mmst.json", "oracle.json", "cv.json")]
large = json.loads((ev / "mmst-large-k.json").read_text())
counts = {s: (work / "bench" / f"{s}.txt").read_text().split("\n")[0] for s in ("train", "val", "test")}


def cell(v):
    return "-" if v is None else f"{v:.2f}"


ks = [str(k) for k in rows[0]["ks"]]
training = f"training {timing['training_s']} s"
log = Path(timing["model"] + ".log.jsonl")
if timing["training_s"] == 0 and log.exists():
    epochs = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    training = (f"training not rerun (MODEL given): its log ({log.name}) records {len(epochs)} epochs in "
                f"{sum(e['seconds'] for e in epochs):.0f} s")
out = []
out.append("# Results\n")
out.append("Produced by `scripts/results.sh` (this file is its output; rerun it to reproduce). "
           f"Machine: {timing['machine']}; date {timing['date']}; time: benchmark {timing['benchmark_s']} s, "
           f"{training}, evaluation {timing['evaluation_s']} s.\n")
out.append("Data: the SUMO benchmark (`scripts/make-sumo-benchmark.sh`, docs/DATA.md): "
           f"train {counts['train']}, val {counts['val']}, test {counts['test']} (the Berlin network, never "
           "seen in training). MMST: the `cpu` preset, "
           f"{timing['epochs']} epochs, SPS, alpha 1, beta 1, n 32, L2 (`{timing['model']}`).\n")
out.append("Metrics are the standard ones (devkit): minADE_k / minFDE_k in metres, MissRate_k at 2 m, "
           "OffRoadRate over all predicted trajectories. MMST's samples are iid draws from the prior, so its "
           "top-k is its first k samples; the physics baselines have one mode (\"-\" above it).\n")
out.append("## Table III on the Berlin test split: minADE_k / minFDE_k\n")
out.append("| model | parameters | " + " | ".join(f"k={k}" for k in ks) + " |")
out.append("|---|---|" + "---|" * len(ks))
for r in rows:
    out.append(f"| {r['model']} | {r['parameters']:,} | " +
               " | ".join(f"{cell(r['minADE'][k])} / {cell(r['minFDE'][k])}" for k in ks) + " |")
out.append("")
out.append("## MissRate_k and OffRoadRate\n")
out.append("| model | " + " | ".join(f"MR k={k}" for k in ks) + " | OffRoadRate |")
out.append("|---|" + "---|" * (len(ks) + 1))
for r in rows:
    out.append(f"| {r['model']} | " + " | ".join(cell(r['missRate'][k]) for k in ks) + f" | {cell(r['offRoadRate'])} |")
out.append("")
out.append(f"## Large k (the paper's figures 3 and 4), first {large['samples']} test samples\n")
lk = [str(k) for k in large["ks"]]
out.append("| k | " + " | ".join(lk) + " |")
out.append("|---|" + "---|" * len(lk))
out.append("| minADE_k | " + " | ".join(cell(large["minADE"][k]) for k in lk) + " |")
out.append("| minFDE_k | " + " | ".join(cell(large["minFDE"][k]) for k in lk) + " |")
out.append("| MissRate_k | " + " | ".join(cell(large["missRate"][k]) for k in lk) + " |")
out.append("")
out.append("## Not in this report yet\n")
out.append("- MTP and CoverNet baselines (issue 4), Table I (MoN n) and Table II (distance) ablations, and the "
           "figures as PNG plots.\n"
           "- The paper's own setting on nuScenes, for a user who has it (not run here: no nuScenes copy can be "
           "downloaded on this machine):\n\n"
           "  ```sh\n"
           "  mmst data nuscenes --dataroot /data/nuscenes --version v1.0-trainval --split train --out nu-train\n"
           "  mmst data nuscenes --dataroot /data/nuscenes --version v1.0-trainval --split train_val --out nu-val\n"
           "  mmst data nuscenes --dataroot /data/nuscenes --version v1.0-trainval --split val --out nu-test\n"
           "  mmst train --data nu-train --val nu-val --preset paper --epochs 360 --batch 64 --n 32 --out mmst-paper.mmst\n"
           "  mmst eval --model mmst-paper.mmst --data nu-test --k 1,5,10,20,50,100,200 --json paper.json\n"
           "  ```\n")
print("\n".join(out))
