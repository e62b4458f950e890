#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install every package, build, then start the
# prediction service with the shipped default model, wait until it is ready, answer a real request
# (client/examples/request.json) through the client, show the metrics it counted, and stop it.
# Env: PORT (default 50051), METRICS_PORT (default 9090), KEEP_RUNNING=1 to leave the server up.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
bin=${BUILD_DIR:-build}/bin
port=${PORT:-50051}
metrics_port=${METRICS_PORT:-9090}
"$bin/mmst" info --model model/weights/mmst-cpu.mmst | tail -n 1
"$bin/mmst-server" --port "$port" --metrics-port "$metrics_port" &
server=$!
trap 'kill -TERM $server 2>/dev/null || true; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 1 300); do
  if "$bin/mmst-client" info --target "127.0.0.1:$port" --deadline-ms 500 --attempts 1 >/dev/null 2>&1; then break; fi
  sleep 0.2
done
echo "--- PredictTrajectories(client/examples/request.json), first trajectory:"
"$bin/mmst-client" predict --target "127.0.0.1:$port" --request client/examples/request.json \
  | /usr/bin/python3 -c 'import json,sys; r=json.load(sys.stdin)["prediction"]; t=r["trajectories"][0]
print("agent", r["agent_id"], "k =", len(r["trajectories"]))
for p in t["world"]: print("  t=%6.2f s  x=%7.2f  y=%6.2f" % (p["time_s"], p["x"], p.get("y", 0.0)))'
echo "--- metrics:"
/usr/bin/python3 -c "import urllib.request; print(''.join(l for l in urllib.request.urlopen('http://127.0.0.1:$metrics_port/metrics').read().decode().splitlines(True) if l.startswith(('mmst_requests_total', 'mmst_trajectories_sampled_total'))), end='')"
if [[ "${KEEP_RUNNING:-0}" == 1 ]]; then trap - EXIT; echo "server running (pid $server)"; wait $server; fi
