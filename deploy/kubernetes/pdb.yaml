apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: mmst-server
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mmst
      app.kubernetes.io/component: server
