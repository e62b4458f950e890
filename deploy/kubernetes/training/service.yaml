# The rendezvous of a training job: a headless Service over its pods, so that rank 0's pod has the
# DNS name mmst-train-0.mmst-train (the Job's pods set subdomain: mmst-train). Rank 0 serves the
# group's store (c10d TCPStore) on port 29500; the ranks find each other through it. Not-ready
# addresses are published: the ranks have no readiness probe and must resolve from their start.
apiVersion: v1
kind: Service
metadata:
  name: mmst-train
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: training
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: training
  ports:
    - name: rendezvous
      port: 29500
      targetPort: 29500
