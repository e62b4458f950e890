#!/usr/bin/env bash
# deploy/ is checked by real tools: yamllint with the project's rules, promtool on the scrape config
# and the rules, the manifest checker (schemas, cross-references, metric names against
# server/metrics.cc), the dashboard is what its generator writes; and a broken manifest fails.
# Usage: deploy_test.sh REPO_ROOT
source "$(dirname "$0")/test_lib.sh"
root=$(cd "$1" && pwd)
cd "$root"
yamllint -c deploy/.yamllint deploy/ || fail "yamllint"
promtool check config deploy/prometheus/prometheus.yml >/dev/null || fail "promtool check config"
promtool check rules deploy/prometheus/rules/*.yml >/dev/null || fail "promtool check rules"
/usr/bin/python3 deploy/check_manifests.py "$root" || fail "manifest checks"
# The committed dashboard is the generator's output.
cp -r deploy/grafana "$work/grafana"
/usr/bin/python3 "$work/grafana/make_dashboard.py" >/dev/null
cmp -s "$work/grafana/dashboards/mmst.json" deploy/grafana/dashboards/mmst.json || fail "dashboard differs from make_dashboard.py's"

# Broken copies must fail, naming the problem.
broken() {  # broken NAME SED_EXPR FILE EXPECTED_MESSAGE
  rm -rf "$work/repo" && mkdir -p "$work/repo/server" "$work/repo/tools" "$work/repo/training" "$work/repo/model/mmst"
  cp -r deploy "$work/repo/deploy" && cp server/metrics.cc "$work/repo/server/" && cp tools/train.cc "$work/repo/tools/"
  cp training/train_config.h "$work/repo/training/" && cp model/mmst/loss_config.h "$work/repo/model/mmst/"
  sed -i "$2" "$work/repo/$3"
  if /usr/bin/python3 deploy/check_manifests.py "$work/repo" 2>"$work/err"; then fail "$1 passed the checks"; fi
  grep -q "$4" "$work/err" || fail "$1: message was: $(cat "$work/err")"
}
broken "fractional CPU" 's/cpu: "2"/cpu: "1500m"/' deploy/kubernetes/deployment.yaml "must be equal integers"
broken "training world size" 's/value: "2"$/value: "3"/' deploy/kubernetes/training/job.yaml "WORLD_SIZE '3' must equal completions 2"
broken "training flag" 's/- --group-timeout/- --group-timeout-s/' deploy/kubernetes/training/job.yaml "has no flag --group-timeout-s"
broken "training rendezvous" 's/value: mmst-train-0.mmst-train/value: mmst-train-1.mmst-train/' \
  deploy/kubernetes/training/job.yaml "must be rank 0's pod"
broken "unknown HPA metric" 's/name: mmst_queue_depth/name: mmst_queue_length/' deploy/kubernetes/hpa.yaml "not exported"
broken "short grace" 's/terminationGracePeriodSeconds: 35/terminationGracePeriodSeconds: 20/' deploy/kubernetes/deployment.yaml \
  "must exceed preStop"
broken "dangling service" 's/targetPort: metrics/targetPort: prom/' deploy/kubernetes/service.yaml "no container port name"
broken "unknown metric in a rule" 's/mmst_worker_busy_seconds_total\[1m\]))/mmst_worker_idle_seconds_total[1m]))/' \
  deploy/prometheus/rules/mmst.yml "neither exported"
rm -rf "$work/repo" && cp -r deploy "$work/bad" && sed -i 's/^groups:/groupz:/' "$work/bad/prometheus/rules/mmst.yml"
if promtool check rules "$work/bad/prometheus/rules/mmst.yml" >/dev/null 2>&1; then fail "promtool accepted broken rules"; fi
echo "deploy: ok"
