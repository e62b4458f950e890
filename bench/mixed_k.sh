#!/usr/bin/env bash
# Mixed-k traffic against one server (shipped model, default batching): small requests (k = 10,
# 100 ms deadline) alone, large ones (k = 4000, 2 s deadline) alone, then both side by side.
# Prints, per run, the OK rate, latency and each error code's count (docs/RELIABILITY.md).
# Usage: bench/mixed_k.sh [SECONDS]   (default 10)   Env: WORKERS (default: all CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-10}
bin=build/bin
out=$(mktemp -d)
port=$((20000 + RANDOM % 20000))
"$bin/mmst-server" --host 127.0.0.1 --port "$port" --metrics-port 0 ${WORKERS:+--workers $WORKERS} >"$out/server.log" 2>&1 &
server=$!
trap 'kill -TERM "$server" 2>/dev/null || true; rm -rf "$out"' EXIT
for _ in $(seq 1 300); do
  "$bin/mmst-client" info --target "127.0.0.1:$port" --deadline-ms 300 --attempts 1 >/dev/null 2>&1 && break
  sleep 0.2
done
small=(--concurrency 8 --k 10 --deadline-ms 100)
large=(--concurrency 2 --k 4000 --deadline-ms 2000)
load() { "$bin/mmst-load" --target "127.0.0.1:$port" "$@" >/dev/null; }
load "${small[@]}" --duration "$seconds" --json "$out/small-alone.json"
load "${large[@]}" --duration "$seconds" --json "$out/large-alone.json"
load "${large[@]}" --duration "$((seconds + 2))" --json "$out/large-mixed.json" &
large_pid=$!
sleep 1
load "${small[@]}" --duration "$seconds" --json "$out/small-mixed.json"
wait "$large_pid"
/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("run          k     callers  OK/s    p50_ms  p99_ms  requests  errors")
for name in ("small-alone", "large-alone", "small-mixed", "large-mixed"):
    r = json.load(open(f"{out}/{name}.json"))
    print(f"{name:<12} {r['k']:<5} {r['concurrency']:<8} {r['rps']:<7.1f} {r['latency_ms']['p50']:<7.1f} "
          f"{r['latency_ms']['p99']:<7.1f} {r['requests']:<9} {r['errors'] or '-'}")
PY
