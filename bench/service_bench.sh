#!/usr/bin/env bash
# Service benchmark: starts mmst-server (shipped model) in three batching modes and runs mmst-load
# at several concurrencies and k, on loopback:
#   wait:   --max-batch 32 --max-queue-delay-us 2000 (a request waits up to 2 ms for company)
#   greedy: --max-batch 32 --max-queue-delay-us 0    (whatever is queued joins, no waiting)
#   none:   --max-batch 1                            (every request alone: unbatched)
# Prints one line per run and the throughput ratios against "none"; writes every report to OUT_DIR.
# Usage: bench/service_bench.sh [OUT_DIR] [SECONDS_PER_RUN]   Env: WORKERS (default: all CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/mmst-service-bench}
seconds=${2:-8}
bin=build/bin
mkdir -p "$out"
port=$((20000 + RANDOM % 20000))
run_server() {  # run_server DELAY_US MAX_BATCH
  "$bin/mmst-server" --host 127.0.0.1 --port "$port" --metrics-port 0 --max-queue-delay-us "$1" --max-batch "$2" \
    ${WORKERS:+--workers $WORKERS} >"$out/server.log" 2>&1 &
  server=$!
  for _ in $(seq 1 300); do
    "$bin/mmst-client" info --target "127.0.0.1:$port" --deadline-ms 300 --attempts 1 >/dev/null 2>&1 && return
    sleep 0.2
  done
  echo "server did not start" >&2; exit 1
}
printf '%-9s %-5s %-6s %10s %14s %9s %9s\n' batching conc k req/s trajectories/s p50_ms p99_ms
for mode in wait greedy none; do
  case $mode in wait) run_server 2000 32 ;; greedy) run_server 0 32 ;; none) run_server 0 1 ;; esac
  for k in 10 100; do
    for c in 1 8 32; do
      f="$out/$mode-c$c-k$k.json"
      "$bin/mmst-load" --target "127.0.0.1:$port" --concurrency "$c" --duration "$seconds" --k "$k" --deadline-ms 10000 \
        --json "$f" >/dev/null
      /usr/bin/python3 -c "import json; r=json.load(open('$f')); print('%-9s %-5d %-6d %10.1f %14.0f %9.1f %9.1f' % ('$mode', $c, $k, r['rps'], r['trajectories_per_s'], r['latency_ms']['p50'], r['latency_ms']['p99']))"
    done
  done
  kill -TERM "$server"; wait "$server" || true
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("\nthroughput ratio against unbatched (none):   wait   greedy")
for k in (10, 100):
    for c in (1, 8, 32):
        rps = {m: json.load(open(f"{out}/{m}-c{c}-k{k}.json"))["rps"] for m in ("wait", "greedy", "none")}
        print(f"  k={k:<4} concurrency={c:<3}                    {rps['wait'] / rps['none']:5.2f}  {rps['greedy'] / rps['none']:5.2f}")
PY
