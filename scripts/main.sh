#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install every package, build, then start the
# prediction service with the shipped default model, wait until it is ready, answer a real request
# (client/examples/request.json) through the client, draw the answer on its map, show the metrics
# that moved, and stop it.
# Env: PORT (default 50051), METRICS_PORT (default 9090), PNG (the drawing; default build/main-answer.png),
# KEEP_RUNNING=1 to leave the server up.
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
png=${PNG:-$PWD/${BUILD_DIR:-build}/main-answer.png}
answer=$(mktemp)
echo "--- PredictTrajectories(client/examples/request.json), first trajectory:"
start=$(date +%s.%N)
"$bin/mmst-client" predict --target "127.0.0.1:$port" --request client/examples/request.json --png "$png" >"$answer"
end=$(date +%s.%N)
/usr/bin/python3 - "$answer" "$start" "$end" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
p = r["prediction"]
t = p["trajectories"][0]
print(f"model {r['model_name']} version {r['model_version']}; agent {p['agent_id']}, k = {len(p['trajectories'])}, "
      f"answered in {1000 * (float(sys.argv[3]) - float(sys.argv[2])):.0f} ms with the client process's start "
      "(the server's own time: mmst_request_duration_seconds_sum below)")
for q in t["world"]:
    print("  t=%6.2f s  x=%7.2f  y=%6.2f" % (q["time_s"], q["x"], q.get("y", 0.0)))
PY
rm -f "$answer"
echo "--- the answer drawn on its map (past blue, predictions red): $png"
echo "--- metrics that moved:"
/usr/bin/python3 -c "
import urllib.request
text = urllib.request.urlopen('http://127.0.0.1:$metrics_port/metrics').read().decode()
for line in text.splitlines():
    if line.startswith(('mmst_requests_total', 'mmst_trajectories_sampled_total', 'mmst_request_duration_seconds_sum')) \\
            and float(line.rsplit(' ', 1)[1]) != 0:
        print(line)"
if [[ "${KEEP_RUNNING:-0}" == 1 ]]; then trap - EXIT; echo "server running (pid $server)"; wait $server; fi
