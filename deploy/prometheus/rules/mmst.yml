# Recording rules (what the dashboard and the HPA adapter read) and alerts of the prediction
# service. Metric names: server/README.md.
groups:
  - name: mmst-recording
    rules:
      - record: mmst:trajectories_sampled:rate1m
        expr: sum(rate(mmst_trajectories_sampled_total[1m]))
      - record: mmst:agents_predicted:rate1m
        expr: sum(rate(mmst_agents_predicted_total[1m]))
      - record: mmst:requests:rate1m
        expr: sum by (method, code) (rate(mmst_requests_total[1m]))
      - record: mmst:requests_by_version:rate1m
        # Which model version answers how much: a rollout or an A/B split, per model and version.
        expr: sum by (model, version, code) (rate(mmst_requests_total{model!=""}[1m]))
      - record: mmst:request_duration_seconds_by_version:p99_1m
        expr: |
          histogram_quantile(0.99, sum by (model, version, le)
            (rate(mmst_request_duration_seconds_bucket{method!~"GetModelInfo|ListModels",model!=""}[1m])))
      - record: mmst:request_errors:ratio_rate1m
        # Server-side failures only: a caller's INVALID_ARGUMENT is not the service's error rate.
        expr: |
          sum(rate(mmst_requests_total{code!~"OK|INVALID_ARGUMENT|CANCELLED"}[1m]))
            / clamp_min(sum(rate(mmst_requests_total[1m])), 1e-9)
      - record: mmst:request_duration_seconds:p50_1m
        expr: histogram_quantile(0.5, sum by (le) (rate(mmst_request_duration_seconds_bucket{method!~"GetModelInfo|ListModels"}[1m])))
      - record: mmst:request_duration_seconds:p99_1m
        expr: histogram_quantile(0.99, sum by (le) (rate(mmst_request_duration_seconds_bucket{method!~"GetModelInfo|ListModels"}[1m])))
      - record: mmst:queue_wait_seconds:p99_1m
        expr: histogram_quantile(0.99, sum by (le) (rate(mmst_queue_wait_seconds_bucket[1m])))
      - record: mmst:batch_size_agents:mean1m
        expr: sum(rate(mmst_batch_size_agents_sum[1m])) / clamp_min(sum(rate(mmst_batch_size_agents_count[1m])), 1e-9)
      - record: mmst:queue_depth:max
        # A server's requests waiting, over all the model versions it serves.
        expr: max(sum without (model, version) (mmst_queue_depth))
      - record: mmst:queue_saturation:max
        # Each version has its own queue of --max-queue.
        expr: max(mmst_queue_depth / ignoring (model, version) group_left mmst_queue_capacity)
      - record: mmst:worker_utilisation:rate1m
        # busy seconds per second per worker, averaged over workers: 1 = always computing
        expr: avg(rate(mmst_worker_busy_seconds_total[1m]))

  - name: mmst-alerts
    rules:
      - alert: MmstDown
        expr: up{job="mmst"} == 0
        for: 1m
        labels: {severity: page}
        annotations:
          summary: "mmst-server {{ $labels.instance }} is not being scraped"
      - alert: MmstHighErrorRate
        expr: mmst:request_errors:ratio_rate1m > 0.05
        for: 5m
        labels: {severity: page}
        annotations:
          summary: "{{ $value | humanizePercentage }} of prediction calls fail (INTERNAL, DEADLINE_EXCEEDED, RESOURCE_EXHAUSTED, ...)"
      - alert: MmstHighP99Latency
        expr: mmst:request_duration_seconds:p99_1m > 0.5
        for: 5m
        labels: {severity: ticket}
        annotations:
          summary: "p99 prediction latency is {{ $value | humanizeDuration }}"
      - alert: MmstQueueSaturated
        expr: mmst:queue_saturation:max > 0.8
        for: 2m
        labels: {severity: page}
        annotations:
          summary: "a server's queue is {{ $value | humanizePercentage }} full: requests will be refused (RESOURCE_EXHAUSTED); scale out"
      - alert: MmstNoSamples
        # Traffic arrives but nothing is sampled: the workers are stuck or every call fails.
        expr: sum(rate(mmst_requests_total{method=~"PredictTrajectories|PredictScene"}[5m])) > 0 and mmst:trajectories_sampled:rate1m == 0
        for: 5m
        labels: {severity: page}
        annotations:
          summary: "requests arrive but no trajectories are sampled"
      - alert: MmstModelLoadFailed
        # A version dropped into the model repository was refused (corrupt, wrong geometry, too
        # large): the versions before it keep serving; the server's log and ListModels say why.
        expr: increase(mmst_model_load_failures_total[10m]) > 0
        labels: {severity: ticket}
        annotations:
          summary: "model {{ $labels.model }}: a version failed to load on {{ $labels.instance }} (mmst-client models says why)"
      - alert: MmstNoModelVersion
        # A model the repository holds has no version loaded: calls naming it fail (NOT_FOUND, or
        # UNAVAILABLE and health NOT_SERVING for the default model).
        expr: mmst_model_versions_loaded == 0
        for: 2m
        labels: {severity: page}
        annotations:
          summary: "model {{ $labels.model }} has no version serving on {{ $labels.instance }}"
