# The model repository every server pod reads: MODEL/VERSION/ folders of one checkpoint each
# (docs/DESIGN.md, "Model repository"). ReadWriteMany so that a training Job or an operator can
# add versions while the servers read them; copy a version in under a dot-name and rename it into
# place, so no server reads a half-written checkpoint.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mmst-models
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: models
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 2Gi
