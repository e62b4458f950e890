#!/usr/bin/env bash
# A real Prometheus (Debian's) on loopback with the shipped scrape config and rules, scraping a
# running mmst-server under a short load from mmst-load: through Prometheus's HTTP API the
# recording rules give a non-zero trajectories/s and a finite p99, and the rule groups are healthy.
# Usage: prometheus_live_test.sh BIN_DIR MODEL REPO_ROOT
source "$(dirname "$0")/test_lib.sh"
bin=$(cd "$1" && pwd)
model=$(realpath "$2")
root=$(cd "$3" && pwd)
command -v prometheus >/dev/null || fail "prometheus is not installed (scripts/install-deps.sh)"

p=$(port); m=$(port); q=$(port)
"$bin/mmst-server" --model "$model" --host 127.0.0.1 --port "$p" --metrics-port "$m" --workers 2 >"$work/server.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 300); do grep -q "serving" "$work/server.log" && break; sleep 0.1; done
grep -q "serving" "$work/server.log" || fail "server did not start"

# The shipped config and rules; only the targets file is this run's.
cp -r "$root/deploy/prometheus" "$work/prom"
rm -f "$work/prom/targets/"*.json
printf '[{"targets": ["127.0.0.1:%s"], "labels": {"deployment": "test"}}]\n' "$m" >"$work/prom/targets/test.json"
prometheus --config.file="$work/prom/prometheus.yml" --storage.tsdb.path="$work/data" \
  --web.listen-address="127.0.0.1:$q" >"$work/prom.log" 2>&1 &
pids+=($!)
api() { curl -sf "http://127.0.0.1:$q/api/v1/$1"; }
for _ in $(seq 1 100); do api "status/config" >/dev/null 2>&1 && break; sleep 0.2; done
api "status/config" >/dev/null || { cat "$work/prom.log"; fail "prometheus did not start"; }

"$bin/mmst-load" --target "127.0.0.1:$p" --concurrency 2 --duration 40 --k 10 --json "$work/load.json" >/dev/null &
load=$!
ok=0
for _ in $(seq 1 90); do
  sleep 1
  api "query?query=mmst:trajectories_sampled:rate1m" >"$work/tps.json" || continue
  api "query?query=mmst:request_duration_seconds:p99_1m" >"$work/p99.json" || continue
  if /usr/bin/python3 - "$work/tps.json" "$work/p99.json" <<'PY'
import json, math, sys
tps = json.load(open(sys.argv[1]))["data"]["result"]
p99 = json.load(open(sys.argv[2]))["data"]["result"]
ok = tps and float(tps[0]["value"][1]) > 0 and p99 and math.isfinite(float(p99[0]["value"][1])) \
    and float(p99[0]["value"][1]) > 0
sys.exit(0 if ok else 1)
PY
  then ok=1; break; fi
done
[[ $ok == 1 ]] || { cat "$work/tps.json" "$work/p99.json"; fail "no non-zero trajectories/s and finite p99 from the recording rules"; }
api "targets" | grep -q '"health":"up"' || fail "the target is not up"
api "rules" >"$work/rules.json"
/usr/bin/python3 - "$work/rules.json" <<'PY' || fail "rule groups: $(head -c 600 "$work/rules.json")"
import json, sys
groups = json.load(open(sys.argv[1]))["data"]["groups"]
names = {g["name"] for g in groups}
assert {"mmst-recording", "mmst-alerts"} <= names, names
bad = [r["name"] for g in groups for r in g["rules"] if r.get("health") not in ("ok", "unknown")]
assert not bad, bad
PY
kill "$load" 2>/dev/null || true
echo "prometheus live: ok ($(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["data"]["result"][0]["value"][1])' "$work/tps.json") trajectories/s)"
