# Prometheus Operator: scrape every server pod's /metrics.
apiVersion: monitoring.coreos.com/v1
kind: PodMonitor
metadata:
  name: mmst-server
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: mmst
      app.kubernetes.io/component: server
  podMetricsEndpoints:
    - port: metrics
      path: /metrics
      interval: 5s
