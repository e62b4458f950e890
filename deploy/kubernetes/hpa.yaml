# Scale on the queue: the average number of requests waiting per pod (mmst_queue_depth, served to
# the HPA by a custom-metrics adapter such as prometheus-adapter from the PodMonitor's scrapes).
# Queued work is the signal that the pinned workers are saturated; CPU is always near its limit
# under load and says little.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: mmst-server
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: mmst-server
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Pods
      pods:
        metric:
          name: mmst_queue_depth
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Percent
          value: 100
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
