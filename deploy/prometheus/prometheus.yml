# Prometheus scrape config for mmst-server. Targets come from file service discovery
# (targets/*.json: host:metrics-port of each server), so the same file serves the compose stack
# (targets/compose.json) and ad-hoc runs; on Kubernetes use the PodMonitor instead.
global:
  scrape_interval: 5s       # the latency panels and alerts work on 1 m windows
  evaluation_interval: 5s
  external_labels:
    service: mmst

rule_files:
  - rules/*.yml

scrape_configs:
  - job_name: mmst
    metrics_path: /metrics
    file_sd_configs:
      - files:
          - targets/*.json
        refresh_interval: 10s
