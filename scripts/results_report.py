#!/usr/bin/env python3
"""Writes docs/RESULTS.md (to stdout) and the figures (DOCS/figures/*.png) from the JSON files
scripts/results.sh produced. Every figure comes from those files; nothing is typed in by hand.
Usage: results_report.py WORK_DIR DOCS_DIR"""
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

work, docs = Path(sys.argv[1]), Path(sys.argv[2])
ev = work / "eval"
timing = json.loads((work / "timing.json").read_text())
counts = {s: (work / "bench" / f"{s}.txt").read_text().split("\n")[0] for s in ("train", "val", "test")}


def load(name):
    p = ev / f"{name}.json"
    return json.loads(p.read_text()) if p.exists() else None


def cell(v, digits=2):
    return "-" if v is None else f"{v:.{digits}f}"


def run_log(name):
    p = work / "runs" / f"{name}.mmst.log.jsonl"
    if not p.exists():
        return None
    return [json.loads(line) for line in p.read_text().splitlines() if line.strip()]


mmst = load("mmst")
ks = [str(k) for k in mmst["ks"]]
baselines = [n for n in ("mtp5", "mtp16", "covernet2", "covernet4", "covernet8") if load(n)]
short_mmst = load("n32")
if short_mmst:
    short_mmst = dict(short_mmst, model=f"{short_mmst['model']}, short schedule")
table3 = [("mmst", mmst)] + ([("n32", short_mmst)] if short_mmst else []) + [(n, load(n)) for n in baselines] + \
    [("oracle", load("oracle")), ("cv", load("cv"))]

# The model as the repository names it (results.sh may have read it from a copy of the tree).
model_path = timing["model"]
if "/model/weights/" in model_path:
    model_path = "model/weights/" + model_path.split("/model/weights/")[-1]
timing["model"] = model_path
log = Path(model_path + ".log.jsonl")
if timing["training_s"] == 0 and log.exists():
    stages = []
    for p in (Path(model_path.removesuffix(".mmst") + ".pretrain.log.jsonl"), log):
        if p.exists():
            epochs = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
            stages.append(f"{p.name} records {len(epochs)} epochs in {sum(e['seconds'] for e in epochs):.0f} s")
    training = "MMST training not rerun (MODEL given): " + "; ".join(stages)
else:
    training = f"MMST training {timing['training_s']} s"
out = ["# Results\n"]
bench_time = (f"benchmark {timing['benchmark_s']} s" if timing["benchmark_s"] > 0
              else "benchmark reused from an earlier run of the same script")
out.append("Produced by `scripts/results.sh` (this file and `docs/figures/` are its output; rerun it to "
           f"reproduce). Machine: {timing['machine']}; date {timing['date']}. Time: {bench_time}, {training}, MMST evaluation {timing['evaluation_s']} s, ablations "
           f"{timing['ablations_s']} s, baselines {timing['baselines_s']} s; {timing['total_s']} s in all.\n")
def model_description():
    """The evaluated MMST checkpoint as `mmst info` described it (results.sh saved it)."""
    info = work / "model-info.txt"
    if not info.exists():
        return f"`{timing['model']}`"
    text = info.read_text()
    config = json.loads(text[:text.index("\n}\n") + 2])
    meta = next((json.loads(line[len("metadata: "):]) for line in text.splitlines() if line.startswith("metadata: ")), {})
    train = meta.get("train", {})
    loss = train.get("loss", {})
    parts = [f"the `{config['preset']}` preset", f"{config.get('output_head', 'positions')} head"]
    if train:
        opt = train.get("optimizer", "sps")
        parts.append("SPS" if opt == "sps" else f"Adam (lr {train.get('adam_lr')}, {train.get('lr_schedule', 'constant')})")
    if loss:
        parts.append(f"n {loss.get('n_samples')}, {loss.get('distance', 'l2').upper()}, alpha {loss.get('alpha')}, "
                     f"beta {loss.get('beta')}, ELBO weight {loss.get('elbo_weight', 0)}, off-road weight "
                     f"{loss.get('offroad_weight', 0)}")
    if meta.get("init_from"):
        parts.append(f"fine-tuned from `{meta['init_from']}` for its last {meta.get('epochs_done')} epochs")
    return ", ".join(parts) + f" (`{timing['model']}`)"


ablation_options = timing.get("ablation_options", "")
ablation_recipe = (f"the `cpu` preset trained with `{ablation_options}`" if ablation_options
                   else "the faithful `cpu` preset (SPS, MoN only)")
out.append("Data: the SUMO benchmark (`scripts/make-sumo-benchmark.sh`, docs/DATA.md): "
           f"train {counts['train']}, val {counts['val']}, test {counts['test']} (the Berlin network, never "
           f"seen in training). MMST: {model_description()}. Its OffRoadRate here is of the model's own "
           "draws (the server's on-road preference is off in `mmst eval` unless asked for; docs/RESULTS.md's "
           "first section has both). Ablations (Tables I and II): " + ablation_recipe + ", every other "
           "option at its default.\n")
bb = f"ResNet-{timing['backbone'].replace('resnet', '')}" + \
    ("" if timing["backbone_width"] == 64 else f" at width {timing['backbone_width']}")
sched = "whole epochs" if timing["baseline_steps"] == 0 else f"at most {timing['baseline_steps']} steps an epoch"
out.append(f"Baselines: MTP and CoverNet on a {bb} backbone trained from scratch (the paper used ResNet-50 "
           "pre-trained on ImageNet, which cannot be downloaded here) over the same global chunk M and motion "
           f"state as MMST, hidden FC 4096 as the devkit, Adam (lr 5e-4), {timing['baseline_epochs']} epochs, "
           f"{sched}, batch 64. CoverNet's sets are greedy covers of the training futures (max pointwise "
           "distance <= epsilon).\n")
out.append("\"short schedule\" rows (the Table I n = 32 run, MTP, CoverNet) all trained for "
           f"{timing['ablation_epochs']} epochs of at most {timing['ablation_steps']} steps of batch 64: equal budgets, "
           "far less than the main MMST model's.\n")
out.append("Metrics are the standard ones (devkit): minADE_k / minFDE_k in metres, MissRate_k at 2 m, "
           "OffRoadRate over all predicted trajectories. MMST's samples are iid draws from the prior, so its "
           "top-k is its first k samples; the baselines rank their modes by probability; \"-\" where a model "
           "has fewer modes than k.\n")
out.append("## Table III on the Berlin test split: minADE_k / minFDE_k\n")
out.append("| model | parameters | " + " | ".join(f"k={k}" for k in ks) + " |")
out.append("|---|---|" + "---|" * len(ks))
for _, r in table3:
    out.append(f"| {r['model']} | {r['parameters']:,} | " +
               " | ".join(f"{cell(r['minADE'][k])} / {cell(r['minFDE'][k])}" for k in ks) + " |")
out.append("")
out.append("## MissRate_k and OffRoadRate\n")
out.append("| model | " + " | ".join(f"MR k={k}" for k in ks) + " | OffRoadRate |")
out.append("|---|" + "---|" * (len(ks) + 1))
for _, r in table3:
    out.append(f"| {r['model']} | " + " | ".join(cell(r['missRate'][k], 3) for k in ks) +
               f" | {cell(r['offRoadRate'], 3)} |")
out.append("")

short = (f"{timing['ablation_epochs']} epochs of at most {timing['ablation_steps']} steps (batch 64), "
         "a shorter schedule than the main model's")
for title, names, label in (("Table I: MoN samples n (L2)", [f"n{n}" for n in (16, 32, 64, 128, 256)], "n"),
                            ("Table II: MoN distance (n 32)", ["l1", "n32", "mix"], "distance")):
    rows = [(n, load(n)) for n in names if load(n)]
    if not rows:
        continue
    out.append(f"## {title}\n")
    out.append(f"MMST, {ablation_recipe}, {short}; Berlin test split.\n")
    sub = [k for k in ("1", "5", "10", "20", "50", "100", "200") if k in ks]
    out.append(f"| {label} | " + " | ".join(f"k={k}" for k in sub) + " | train s |")
    out.append("|---|" + "---|" * (len(sub) + 1))
    for n, r in rows:
        tag = {"l1": "L1", "n32": "L2", "mix": "mix (lambda 0.5)"}.get(n, n[1:]) if label == "distance" else n[1:]
        lg = run_log(n) or []
        secs = sum(e["seconds"] for e in lg)
        out.append(f"| {tag} | " + " | ".join(f"{cell(r['minADE'][k])} / {cell(r['minFDE'][k])}" for k in sub) +
                   f" | {secs:.0f} |")
    out.append("")

out.append("## Training runs\n")
out.append("| run | epochs | steps | train s | samples/s | loader wait share | last val minADE_10 |")
out.append("|---|---|---|---|---|---|---|")
for name in ["n16", "n32", "n64", "n128", "n256", "l1", "mix"] + baselines:
    lg = run_log(name)
    if not lg:
        continue
    val = lg[-1].get("val", {}).get("minADE", {}).get("10")
    out.append(f"| {name} | {len(lg)} | {sum(e['steps'] for e in lg)} | {sum(e['seconds'] for e in lg):.0f} | "
               f"{sum(e['samples_per_second'] for e in lg) / len(lg):.0f} | "
               f"{sum(e['loader_wait_share'] for e in lg) / len(lg):.3f} | {cell(val)} |")
out.append("")

large = load("mmst-large-k")
lk = [str(k) for k in large["ks"]]
out.append(f"## Large k (the paper's figures 3 and 4), first {large['samples']} test samples\n")
out.append("| k | " + " | ".join(lk) + " |")
out.append("|---|" + "---|" * len(lk))
for m in ("minADE", "minFDE", "missRate"):
    out.append(f"| {m}_k | " + " | ".join(cell(large[m][k], 3 if m == "missRate" else 2) for k in lk) + " |")
out.append("")
figures = docs / "figures"
figures.mkdir(parents=True, exist_ok=True)
for metric, fig in (("minADE", "fig3-minade-vs-k.png"), ("minFDE", "fig4-minfde-vs-k.png")):
    plt.figure(figsize=(6, 4))
    xs = [int(k) for k in lk]
    plt.plot(xs, [large[metric][k] for k in lk], "o-", label=mmst["model"])
    for name in baselines:
        r = load(name)
        pts = [(int(k), r[metric][k]) for k in ks if r[metric][k] is not None and int(k) >= 16]
        if pts:
            plt.plot([p[0] for p in pts], [p[1] for p in pts], "s--", label=r["model"])
    for name, style in (("oracle", ":"), ("cv", "-.")):
        r = load(name)
        plt.axhline(r[metric]["1"], linestyle=style, color="gray", label=f"{r['model']} (k=1)")
    plt.xscale("log", base=2)
    plt.xlabel("k")
    plt.ylabel(f"{metric}_k (m)")
    plt.title(f"{metric}_k on the Berlin test split (first {large['samples']} samples for MMST)")
    plt.legend(fontsize=7)
    plt.grid(alpha=0.3)
    plt.tight_layout()
    plt.savefig(figures / fig, dpi=110)
    plt.close()
    out.append(f"![{metric} against k](figures/{fig})\n")

out.append("## The paper's setting on nuScenes (not run here)\n")
out.append("For a user who has nuScenes (no copy can be downloaded on this machine): the `paper` preset, 360 "
           "epochs, the devkit's prediction split.\n\n"
           "```sh\n"
           "mmst data nuscenes --dataroot /data/nuscenes --version v1.0-trainval --split train --out nu-train\n"
           "mmst data nuscenes --dataroot /data/nuscenes --version v1.0-trainval --split train_val --out nu-val\n"
           "mmst data nuscenes --dataroot /data/nuscenes --version v1.0-trainval --split val --out nu-test\n"
           "mmst train --data nu-train --val nu-val --preset paper --epochs 360 --batch 64 --n 32 --out mmst-paper.mmst\n"
           "mmst eval --model mmst-paper.mmst --data nu-test --k 1,5,10,20,50,100,200 --json paper.json\n"
           "mmst train --kind covernet --epsilon 4 --backbone resnet50 --data nu-train --val nu-val --preset paper \\\n"
           "  --optimizer adam --lr 1e-4 --epochs 20 --out covernet4.mmst\n"
           "```\n")
print("\n".join(out))
