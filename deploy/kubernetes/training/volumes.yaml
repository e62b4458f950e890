# The training job's storage: the datasets (`mmst data ...` output: /data/train, /data/val), read
# by every rank, and the checkpoints, written by rank 0 alone. ReadOnlyMany and ReadWriteMany let
# the ranks run on any nodes; size them to the data (the project's 483 k-window SUMO training
# split is about 0.5 GB).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mmst-training-data
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: training
spec:
  accessModes: ["ReadOnlyMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mmst-checkpoints
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: training
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 5Gi
