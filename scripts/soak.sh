#!/usr/bin/env bash
# Overload soak: measures the server's capacity (closed loop), then offers twice that rate for
# MINUTES minutes through mmst-load with deadlines, one load-tester report per minute, and the
# server's resident memory every 10 s. Checks the promise of docs/RELIABILITY.md: no crash; every
# request answered OK, RESOURCE_EXHAUSTED or DEADLINE_EXCEEDED; memory flat after warm-up (last
# sample within 10 % + 50 MiB of the one after the first minute); accepted requests' p99 bounded by
# the deadline. Writes WORK/soak.json and docs/SOAK.md.
# Usage: scripts/soak.sh [MINUTES] [WORK_DIR]   (default 10, /tmp/mmst-soak). Needs a built build/bin.
# Env: K (default 10), DEADLINE_MS (default 500), MODEL (default: the shipped model).
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=${1:-10}
work=${2:-/tmp/mmst-soak}
k=${K:-10}
deadline=${DEADLINE_MS:-500}
model=${MODEL:-model/weights/mmst-cpu.mmst}
mkdir -p "$work"
rm -f "$work"/minute-*.json "$work/memory.txt"
port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
p=$(port); m=$(port)
build/bin/mmst-server --model "$model" --host 127.0.0.1 --port "$p" --metrics-port "$m" >"$work/server.log" 2>&1 &
server=$!
sampler=""
trap 'kill $sampler 2>/dev/null || true; kill -TERM $server 2>/dev/null || true; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 1 300); do grep -q "serving" "$work/server.log" && break; sleep 0.1; done
grep -q "serving" "$work/server.log" || { cat "$work/server.log"; exit 1; }
start=$(date +%s)
( while kill -0 "$server" 2>/dev/null; do
    echo "$(( $(date +%s) - start )) $(awk '/VmRSS/ {print $2}' /proc/$server/status)" >>"$work/memory.txt"
    sleep 10
  done ) &
sampler=$!

build/bin/mmst-load --target "127.0.0.1:$p" --concurrency 8 --duration 20 --k "$k" --deadline-ms 5000 \
  --json "$work/capacity.json" >/dev/null
capacity=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["rps"])' "$work/capacity.json")
rate=$(/usr/bin/python3 -c "print(2 * $capacity)")
echo "soak: capacity $capacity req/s (k = $k, closed loop, 8 callers); offering $rate req/s for $minutes min"
for i in $(seq 1 "$minutes"); do
  build/bin/mmst-load --target "127.0.0.1:$p" --concurrency 128 --rate "$rate" --duration 60 --k "$k" \
    --deadline-ms "$deadline" --json "$work/minute-$i.json" >/dev/null || true
  kill -0 "$server" 2>/dev/null || { echo "soak: the server died in minute $i"; exit 1; }
done
kill $sampler 2>/dev/null || true
/usr/bin/python3 scripts/soak_report.py "$work" "$minutes" "$k" "$deadline" "$0 $*" >docs/SOAK.md
cat docs/SOAK.md
