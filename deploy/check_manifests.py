#!/usr/bin/env python3
"""Schema and consistency checks of deploy/: the Kubernetes manifests, the Prometheus rules and the
Grafana dashboard, against each other and against the metrics the server defines; the training
Job (kubernetes/training/) against its Service, its volumes and the flags `mmst train` takes. Exits non-zero,
naming the file and the field, on the first class of problems found.
Usage: check_manifests.py [REPO_ROOT]"""
import json
import re
import sys
from pathlib import Path

import yaml

root = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent)
deploy = root / "deploy"
errors = []


def err(where, message):
    errors.append(f"{where}: {message}")


def need(doc, path, where):
    node = doc
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            err(where, f"missing {path}")
            return None
        node = node[key]
    return node


# The metrics the server exports, from its source.
metrics_src = (root / "server" / "metrics.cc").read_text()
exported = set(re.findall(r'Name\("(mmst_[a-z_]+)"\)', metrics_src))
if not exported:
    err("server/metrics.cc", "no metric names found")
histograms = set(re.findall(r'BuildHistogram\(\)\s*\.Name\("(mmst_[a-z_]+)"\)', metrics_src))


def known_metric(name, recorded):
    if name in exported or name in recorded:
        return True
    for suffix in ("_bucket", "_sum", "_count"):
        if name.endswith(suffix) and name[: -len(suffix)] in exported:
            return True
    return False


# --- Kubernetes ------------------------------------------------------------------------------
def load_manifests(folder):
    """Every document of folder/*.yaml as (where, doc), and the non-Kustomization ones by kind,
    after checking the Kustomization lists exactly the folder's files and each document's basics."""
    docs = []
    for f in sorted(folder.glob("*.yaml")):
        for i, d in enumerate(yaml.safe_load_all(f.read_text())):
            if d is not None:
                docs.append((f"{f.relative_to(root)}#{i}", d))
    kinds = {}
    for where, d in docs:
        if d.get("kind") == "Kustomization":
            listed = set(d.get("resources", []))
            present = {p.name for p in folder.glob("*.yaml") if p.name != "kustomization.yaml"}
            for missing in sorted(present - listed):
                err(where, f"resources does not list {missing}")
            for extra in sorted(listed - present):
                err(where, f"resources lists {extra}, which does not exist")
            continue
        for key in ("apiVersion", "kind", "metadata.name", "metadata.labels"):
            need(d, key, where)
        kinds.setdefault(d.get("kind"), []).append((where, d))
    return docs, kinds


kdir = deploy / "kubernetes"
docs, by_kind = load_manifests(kdir)

expected_api = {"Deployment": "apps/v1", "Service": "v1", "ConfigMap": "v1", "HorizontalPodAutoscaler": "autoscaling/v2",
                "PodDisruptionBudget": "policy/v1", "PodMonitor": "monitoring.coreos.com/v1",
                "PersistentVolumeClaim": "v1"}
for kind, api in expected_api.items():
    if kind not in by_kind:
        err("deploy/kubernetes", f"no {kind}")
    for where, d in by_kind.get(kind, []):
        if d.get("apiVersion") != api:
            err(where, f"{kind} apiVersion {d.get('apiVersion')} is not {api}")

configmaps = {d["metadata"]["name"]: d.get("data", {}) for _, d in by_kind.get("ConfigMap", [])}
deployments = {}
for where, d in by_kind.get("Deployment", []):
    name = d["metadata"]["name"]
    spec = d.get("spec", {})
    selector = need(d, "spec.selector.matchLabels", where) or {}
    labels = need(d, "spec.template.metadata.labels", where) or {}
    for k, v in selector.items():
        if labels.get(k) != v:
            err(where, f"selector {k}={v} does not match the pod template's labels")
    pod = need(d, "spec.template.spec", where) or {}
    containers = pod.get("containers") or []
    if not containers:
        err(where, "no containers")
    ports = {}
    for c in containers:
        cw = f"{where} container {c.get('name')}"
        if not c.get("image"):
            err(cw, "no image")
        for p in c.get("ports", []):
            if "name" not in p or "containerPort" not in p:
                err(cw, "ports need a name and a containerPort")
            ports[p.get("name")] = p.get("containerPort")
        res = c.get("resources", {})
        req, lim = res.get("requests", {}), res.get("limits", {})
        cpu_req, cpu_lim = str(req.get("cpu", "")), str(lim.get("cpu", ""))
        if not re.fullmatch(r"[1-9][0-9]*", cpu_req) or cpu_req != cpu_lim:
            err(cw, f"CPU request {cpu_req!r} and limit {cpu_lim!r} must be equal integers (exclusive CPUs for pinned workers)")
        if req.get("memory") != lim.get("memory") or not req.get("memory"):
            err(cw, "memory request must equal its limit (Guaranteed QoS)")
        for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
            pr = c.get(probe)
            if not pr:
                err(cw, f"no {probe}")
                continue
            grpc_port = (pr.get("grpc") or {}).get("port")
            if grpc_port not in ports.values():
                err(cw, f"{probe} is not a gRPC probe on a container port")
        startup = c.get("startupProbe") or {}
        budget = startup.get("periodSeconds", 10) * startup.get("failureThreshold", 3)
        if budget < 60:
            err(cw, f"startupProbe allows {budget} s; model load and warm-up need 60 s or more")
        env = {}
        for ref in c.get("envFrom", []):
            cm = (ref.get("configMapRef") or {}).get("name")
            if cm not in configmaps:
                err(cw, f"envFrom names ConfigMap {cm!r}, which is not in the manifests")
            env.update(configmaps.get(cm, {}))
        for key in env:
            if not key.startswith("MMST_"):
                err(cw, f"ConfigMap key {key} is not an MMST_<FLAG> override")
        drain = float(env.get("MMST_GRACE_PERIOD_S", 10))
        pre = ((c.get("lifecycle") or {}).get("preStop") or {}).get("exec", {}).get("command", [])
        pause = float(pre[-1]) if pre and pre[0].endswith("sleep") else 0.0
        grace = pod.get("terminationGracePeriodSeconds", 30)
        if grace <= drain + pause:
            err(where, f"terminationGracePeriodSeconds {grace} must exceed preStop {pause:g} s + drain {drain:g} s")
        # Every mount is a volume of the pod; a volume claim is one of the manifests'; the model
        # repository the server reads is mounted.
        volumes = {v.get("name"): v for v in pod.get("volumes", [])}
        claims = {d["metadata"]["name"] for _, d in by_kind.get("PersistentVolumeClaim", [])}
        for v in volumes.values():
            claim = (v.get("persistentVolumeClaim") or {}).get("claimName")
            if claim is not None and claim not in claims:
                err(where, f"volume {v.get('name')} claims {claim!r}, which is not in the manifests")
        mounts = {}
        for cc in containers + (pod.get("initContainers") or []):
            for m in cc.get("volumeMounts", []):
                if m.get("name") not in volumes:
                    err(f"{where} container {cc.get('name')}", f"mounts {m.get('name')!r}, which is not a volume of the pod")
                mounts[m.get("mountPath")] = m.get("name")
        args = c.get("args", [])
        if "--model-repository" in args:
            repo = args[args.index("--model-repository") + 1]
            if repo not in mounts:
                err(cw, f"--model-repository {repo} is not a mounted volume")
    deployments[name] = (labels, ports)

for where, d in by_kind.get("Service", []):
    sel = d.get("spec", {}).get("selector", {})
    match = [n for n, (labels, _) in deployments.items() if all(labels.get(k) == v for k, v in sel.items())]
    if not sel or not match:
        err(where, "selector matches no Deployment's pods")
    for p in d.get("spec", {}).get("ports", []):
        tp = p.get("targetPort")
        if isinstance(tp, str) and not any(tp in ports for _, (_, ports) in deployments.items()):
            err(where, f"targetPort {tp!r} is no container port name")
services = [d for _, d in by_kind.get("Service", [])]
if not any(s.get("spec", {}).get("clusterIP") == "None" for s in services):
    err("deploy/kubernetes", "no headless Service (clusterIP: None) for client-side round robin")
if not any(s.get("spec", {}).get("clusterIP") != "None" for s in services):
    err("deploy/kubernetes", "no ClusterIP Service")

for where, d in by_kind.get("HorizontalPodAutoscaler", []):
    target = need(d, "spec.scaleTargetRef.name", where)
    if target not in deployments:
        err(where, f"scaleTargetRef {target!r} is not a Deployment here")
    for m in d.get("spec", {}).get("metrics", []):
        name = (m.get(m.get("type", "").lower(), {}).get("metric") or {}).get("name")
        if name and not known_metric(name, set()):
            err(where, f"metric {name!r} is not exported by the server")

for kind in ("PodDisruptionBudget", "PodMonitor"):
    for where, d in by_kind.get(kind, []):
        sel = (d.get("spec", {}).get("selector") or {}).get("matchLabels", {})
        if not any(all(labels.get(k) == v for k, v in sel.items()) for labels, _ in deployments.values()) or not sel:
            err(where, "selector matches no Deployment's pods")
for where, d in by_kind.get("PodMonitor", []):
    for ep in d.get("spec", {}).get("podMetricsEndpoints", []):
        if not any(ep.get("port") in ports for _, ports in deployments.values()):
            err(where, f"port {ep.get('port')!r} is no container port name")

# --- Kubernetes: the training job ----------------------------------------------------------
tdocs, t_kind = load_manifests(kdir / "training")
# The flags `mmst train` takes, from its source: its own, and one per training option of the
# options list (training/train_config.h, model/mmst/loss_config.h: v("key", "flag", ...)).
train_src = (root / "tools" / "train.cc").read_text()
train_flags = set(re.findall(r'(?:add_(?:option|flag)\(|AddChoiceOption\(\*?\w+, )"(--[a-z0-9-]+)"', train_src))
for options in ("training/train_config.h", "model/mmst/loss_config.h"):
    train_flags |= {"--" + f for f in re.findall(r'\bv\("[a-z_.]+", "([a-z0-9-]+)"', (root / options).read_text())}
claims = {d["metadata"]["name"]: d for _, d in t_kind.get("PersistentVolumeClaim", [])}
headless = {d["metadata"]["name"]: (where, d) for where, d in t_kind.get("Service", [])
            if d.get("spec", {}).get("clusterIP") == "None"}
jobs = t_kind.get("Job", [])
if not jobs:
    err("deploy/kubernetes/training", "no Job")
for where, d in jobs:
    if d.get("apiVersion") != "batch/v1":
        err(where, "Job apiVersion is not batch/v1")
    spec = d.get("spec", {})
    name = d["metadata"]["name"]
    if spec.get("completionMode") != "Indexed":
        err(where, "completionMode must be Indexed (the pod's index is its rank)")
    n = spec.get("completions")
    if spec.get("parallelism") != n:
        err(where, f"parallelism {spec.get('parallelism')} must equal completions {n}: every rank runs at once")
    pod = need(d, "spec.template.spec", where) or {}
    labels = need(d, "spec.template.metadata.labels", where) or {}
    if pod.get("restartPolicy") != "Never":
        err(where, "restartPolicy must be Never: a restarted rank cannot rejoin a running group")
    sub = pod.get("subdomain")
    if sub not in headless:
        err(where, f"subdomain {sub!r} is no headless Service here")
    else:
        swhere, svc = headless[sub]
        sel = svc.get("spec", {}).get("selector", {})
        if not sel or any(labels.get(k) != v for k, v in sel.items()):
            err(swhere, "selector does not match the Job's pods")
        if not svc.get("spec", {}).get("publishNotReadyAddresses"):
            err(swhere, "publishNotReadyAddresses must be true: the ranks resolve rank 0 before any is ready")
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    for vname, v in volumes.items():
        claim = (v.get("persistentVolumeClaim") or {}).get("claimName")
        if claim and claim not in claims:
            err(where, f"volume {vname} claims {claim!r}, which is not in the manifests")
    for c in pod.get("containers", []):
        cw = f"{where} container {c.get('name')}"
        cmd, args = c.get("command", []), c.get("args", [])
        if not cmd or not cmd[0].endswith("/mmst") or not args or args[0] != "train":
            err(cw, "must run `mmst train`")
        for a in args:
            if isinstance(a, str) and a.startswith("--") and a not in train_flags:
                err(cw, f"`mmst train` has no flag {a}")
        env = {e["name"]: str(e.get("value", "")) for e in c.get("env", [])}
        if env.get("WORLD_SIZE") != str(n):
            err(cw, f"WORLD_SIZE {env.get('WORLD_SIZE')!r} must equal completions {n}")
        if env.get("MASTER_ADDR") != f"{name}-0.{sub}":
            err(cw, f"MASTER_ADDR {env.get('MASTER_ADDR')!r} must be rank 0's pod, {name}-0.{sub}")
        port = env.get("MASTER_PORT")
        if port not in {str(p.get("containerPort")) for p in c.get("ports", [])}:
            err(cw, f"MASTER_PORT {port!r} is no container port")
        if sub in headless and port not in {str(p.get("port")) for p in headless[sub][1].get("spec", {}).get("ports", [])}:
            err(cw, f"MASTER_PORT {port!r} is no port of Service {sub}")
        mounts = {m["mountPath"]: m for m in c.get("volumeMounts", [])}
        for m in mounts.values():
            if m.get("name") not in volumes:
                err(cw, f"mount {m.get('mountPath')} names no volume")

        def value(flag):
            return args[args.index(flag) + 1] if flag in args and args.index(flag) + 1 < len(args) else None
        for flag, writable in (("--data", False), ("--val", False), ("--out", True)):
            path = value(flag)
            if path is None:
                if flag != "--val":
                    err(cw, f"no {flag}")
                continue
            under = [m for p, m in mounts.items() if path.startswith(p.rstrip("/") + "/")]
            if not under:
                err(cw, f"{flag} {path} is on no mounted volume")
            elif writable and under[0].get("readOnly"):
                err(cw, f"{flag} {path} is on a read-only mount")
        if "--resume" not in args:
            err(cw, "no --resume: a rerun of the Job would start over instead of going on")
        res = c.get("resources", {})
        req, lim = res.get("requests", {}), res.get("limits", {})
        cpu = str(req.get("cpu", ""))
        if not re.fullmatch(r"[1-9][0-9]*", cpu) or cpu != str(lim.get("cpu", "")):
            err(cw, "CPU request and limit must be equal integers")
        used = int(value("--threads") or 0) + int(value("--loader-threads") or 2)
        if re.fullmatch(r"[0-9]+", cpu) and used > int(cpu):
            err(cw, f"--threads + --loader-threads = {used} exceed the {cpu} CPUs requested")
docs += tdocs

# --- Prometheus rules and Grafana ------------------------------------------------------------
recorded = set()
exprs = []
for f in sorted((deploy / "prometheus" / "rules").glob("*.yml")):
    for g in yaml.safe_load(f.read_text()).get("groups", []):
        for r in g.get("rules", []):
            if "record" in r:
                recorded.add(r["record"])
            exprs.append((f"{f.relative_to(root)} {r.get('record') or r.get('alert')}", r.get("expr", "")))
dash = deploy / "grafana" / "dashboards" / "mmst.json"
for p in json.loads(dash.read_text()).get("panels", []):
    for t in p.get("targets", []):
        exprs.append((f"{dash.relative_to(root)} panel {p.get('title')!r}", t.get("expr", "")))
for where, e in exprs:
    for name in re.findall(r"\b(mmst[:_][a-z0-9_:]+)", e):
        if not known_metric(name, recorded):
            err(where, f"{name} is neither exported by the server nor recorded")
for name in ("mmst:trajectories_sampled:rate1m", "mmst:request_duration_seconds:p99_1m"):
    if name not in recorded:
        err("deploy/prometheus/rules", f"no recording rule {name}")

if errors:
    print("\n".join(errors), file=sys.stderr)
    sys.exit(1)
print(f"deploy: {len(docs)} manifests, {len(recorded)} recording rules, {len(exprs)} expressions checked")
