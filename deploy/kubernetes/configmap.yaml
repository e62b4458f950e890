# Server flags as environment overrides (mmst-server reads MMST_<FLAG> for every flag; --help lists
# them). Changing one rolls the Deployment (kustomize's configMapGenerator would add a hash; here the
# Deployment carries a checksum annotation to bump by hand).
apiVersion: v1
kind: ConfigMap
metadata:
  name: mmst-server
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
data:
  MMST_MAX_BATCH: "32"
  MMST_MAX_QUEUE_DELAY_US: "0"
  MMST_MAX_QUEUE: "256"
  MMST_MAX_K: "8192"
  MMST_MAX_AGENTS: "256"
  MMST_MAX_MESSAGE_MB: "64"
  MMST_GRACE_PERIOD_S: "20"
  MMST_WARMUP_PASSES: "3"
