#!/usr/bin/env bash
# What dynamic batching gains at one load: mmst-server (shipped model) with the default greedy
# batching (--max-batch 32, no queue delay) against unbatched (--max-batch 1), ROUNDS rounds that
# alternate the two, each round a fresh server and one closed-loop mmst-load run on loopback.
# Prints every run, then the median throughput of each mode and the median of the per-round ratios.
# Usage: bench/batching_gain.sh [CONCURRENCY] [K] [ROUNDS] [SECONDS]   (defaults 16 100 3 8)
# Env: WORKERS (default: all CPUs), OUT_DIR (reports; default a temporary folder).
set -euo pipefail
cd "$(dirname "$0")/.."
concurrency=${1:-16}
k=${2:-100}
rounds=${3:-3}
seconds=${4:-8}
bin=build/bin
out=${OUT_DIR:-$(mktemp -d)}
mkdir -p "$out"
port=$((20000 + RANDOM % 20000))
server=
trap '[ -n "$server" ] && kill -TERM "$server" 2>/dev/null || true' EXIT
run() {  # run MODE MAX_BATCH ROUND
  "$bin/mmst-server" --host 127.0.0.1 --port "$port" --metrics-port 0 --max-queue-delay-us 0 --max-batch "$2" \
    ${WORKERS:+--workers $WORKERS} >"$out/server-$1-$3.log" 2>&1 &
  server=$!
  local up=
  for _ in $(seq 1 300); do
    if "$bin/mmst-client" info --target "127.0.0.1:$port" --deadline-ms 300 --attempts 1 >/dev/null 2>&1; then up=1; break; fi
    sleep 0.2
  done
  [ -n "$up" ] || { echo "server did not start (log: $out/server-$1-$3.log)" >&2; exit 1; }
  "$bin/mmst-load" --target "127.0.0.1:$port" --concurrency "$concurrency" --duration "$seconds" --k "$k" \
    --deadline-ms 10000 --json "$out/$1-$3.json" >/dev/null
  kill -TERM "$server"; wait "$server" || true
  server=
}
for r in $(seq 1 "$rounds"); do
  run greedy 32 "$r"
  run none 1 "$r"
done
/usr/bin/python3 - "$out" "$rounds" "$concurrency" "$k" <<'PY'
import json, os, statistics, sys
out, rounds, c, k = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
print(f"{os.cpu_count()} CPUs; concurrency {c}, k {k}, {rounds} rounds (reports in {out})")
print("round  mode    trajectories/s  p50_ms  p99_ms")
tps = {"greedy": [], "none": []}
for r in range(1, rounds + 1):
    for mode in ("greedy", "none"):
        rep = json.load(open(f"{out}/{mode}-{r}.json"))
        tps[mode].append(rep["trajectories_per_s"])
        print(f"{r:<6} {mode:<7} {rep['trajectories_per_s']:14.0f} {rep['latency_ms']['p50']:7.1f} {rep['latency_ms']['p99']:7.1f}")
ratios = [g / n for g, n in zip(tps["greedy"], tps["none"])]
print(f"median trajectories/s: greedy {statistics.median(tps['greedy']):.0f}, none {statistics.median(tps['none']):.0f}")
print(f"batching gain (greedy / none), median of {rounds} rounds: {statistics.median(ratios):.2f}x "
      f"(rounds: {', '.join(f'{x:.2f}' for x in ratios)})")
PY
