#!/usr/bin/env python3
"""Writes dashboards/mmst.json, the Grafana dashboard of the prediction service, from the recording
rules of deploy/prometheus/rules/mmst.yml. Rerun after changing the panels: python3 make_dashboard.py"""
import json
from pathlib import Path

PANELS = [
    # title, unit, [(expr, legend)]
    ("Trajectories sampled / s", "short", [("mmst:trajectories_sampled:rate1m", "trajectories/s"),
                                            ("mmst:agents_predicted:rate1m", "agents/s")]),
    ("Requests / s by code", "reqps", [("sum by (code) (mmst:requests:rate1m)", "{{code}}")]),
    ("Request latency p50 / p99", "s", [("mmst:request_duration_seconds:p50_1m", "p50"),
                                        ("mmst:request_duration_seconds:p99_1m", "p99"),
                                        ("mmst:queue_wait_seconds:p99_1m", "queue wait p99")]),
    ("Queue depth", "short", [("sum by (instance, model, version) (mmst_queue_depth)", "{{instance}} {{model}} {{version}}"),
                              ("max(mmst_queue_capacity)", "capacity")]),
    ("Batch size (agents)", "short", [("mmst:batch_size_agents:mean1m", "mean agents per batch")]),
    ("Worker utilisation", "percentunit", [("mmst:worker_utilisation:rate1m", "all workers"),
                                           ("rate(mmst_worker_busy_seconds_total[1m])",
                                            "{{instance}} {{model}} {{version}} worker {{worker}}")]),
    ("Error ratio (server-side)", "percentunit", [("mmst:request_errors:ratio_rate1m", "errors")]),
    ("Requests / s by model version", "reqps",
     [("sum by (model, version) (mmst:requests_by_version:rate1m)", "{{model}} {{version}}")]),
    ("Latency p99 by model version", "s",
     [("mmst:request_duration_seconds_by_version:p99_1m", "{{model}} {{version}}")]),
    ("Model versions loaded; loads and failures / 10 min", "short",
     [("sum by (model) (mmst_model_versions_loaded)", "{{model}} loaded"),
      ("sum by (model) (increase(mmst_model_loads_total[10m]))", "{{model}} loads"),
      ("sum by (model) (increase(mmst_model_load_failures_total[10m]))", "{{model}} failures")]),
]


def panel(i, title, unit, targets):
    return {
        "id": i + 1,
        "type": "timeseries",
        "title": title,
        "datasource": {"type": "prometheus", "uid": "prometheus"},
        "gridPos": {"h": 8, "w": 12, "x": 12 * (i % 2), "y": 8 * (i // 2)},
        "fieldConfig": {"defaults": {"unit": unit}, "overrides": []},
        "options": {"legend": {"displayMode": "list", "placement": "bottom"}},
        "targets": [{"refId": chr(65 + j), "expr": e, "legendFormat": legend,
                     "datasource": {"type": "prometheus", "uid": "prometheus"}}
                    for j, (e, legend) in enumerate(targets)],
    }


dashboard = {
    "uid": "mmst-service",
    "title": "MMST prediction service",
    "tags": ["mmst"],
    "timezone": "utc",
    "schemaVersion": 38,
    "version": 1,
    "refresh": "10s",
    "time": {"from": "now-1h", "to": "now"},
    "panels": [panel(i, *p) for i, p in enumerate(PANELS)],
}
out = Path(__file__).parent / "dashboards" / "mmst.json"
out.write_text(json.dumps(dashboard, indent=2) + "\n")
print(f"wrote {out}")
