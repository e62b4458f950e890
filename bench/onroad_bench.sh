#!/usr/bin/env bash
# What the on-road preference costs a caller: mmst-server (shipped model) with
# --onroad-candidates C for each C, mmst-load on loopback against each in turn, ROUNDS rounds
# interleaved (so drift on a shared machine hits every C alike); prints the median requests/s and
# p50 of each C and scenario and their ratios to C = 1 (the model's own draws).
# Scenarios: one caller k = 10 samples; 8 callers k = 100 samples; one caller k = 5 modes of 200 draws.
# Usage: bench/onroad_bench.sh [OUT_DIR] [SECONDS_PER_RUN] [C...]   (default /tmp/mmst-onroad-bench, 5, 1 4 8)
# Env: ROUNDS (default 3), WORKERS (default: all CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/mmst-onroad-bench}
seconds=${2:-5}
shift $(($# > 2 ? 2 : $#))
candidates=("$@")
((${#candidates[@]})) || candidates=(1 4 8)
bin=build/bin
mkdir -p "$out"
scenarios=("c1-k10:--concurrency 1 --k 10" "c8-k100:--concurrency 8 --k 100" "c1-modes5:--concurrency 1 --k 5 --modes --draws 200")
for round in $(seq 1 "${ROUNDS:-3}"); do
  for c in "${candidates[@]}"; do
    port=$((20000 + RANDOM % 20000))
    "$bin/mmst-server" --host 127.0.0.1 --port "$port" --metrics-port 0 --onroad-candidates "$c" \
      ${WORKERS:+--workers $WORKERS} >"$out/server.log" 2>&1 &
    server=$!
    up=0
    for _ in $(seq 1 300); do
      if "$bin/mmst-client" info --target "127.0.0.1:$port" --deadline-ms 300 --attempts 1 >/dev/null 2>&1; then up=1; break; fi
      sleep 0.2
    done
    ((up)) || { cat "$out/server.log" >&2; echo "onroad_bench: the server did not start" >&2; exit 1; }
    for s in "${scenarios[@]}"; do
      # shellcheck disable=SC2086
      "$bin/mmst-load" --target "127.0.0.1:$port" --duration "$seconds" --deadline-ms 10000 ${s#*:} \
        --json "$out/${s%%:*}-C$c-r$round.json" >/dev/null
    done
    kill -TERM "$server"
    wait "$server" || true
  done
done
/usr/bin/python3 - "$out" "${candidates[@]}" <<'PY'
import glob, json, statistics, sys
out, cands = sys.argv[1], sys.argv[2:]
print("| scenario | C | requests/s (median) | p50 ms | ratio of requests/s to C = 1 |")
print("|---|---|---|---|---|")
for scenario in ["c1-k10", "c8-k100", "c1-modes5"]:
    base = None
    for c in cands:
        runs = [json.load(open(f)) for f in sorted(glob.glob(f"{out}/{scenario}-C{c}-r*.json"))]
        rps = statistics.median(r["rps"] for r in runs)
        p50 = statistics.median(r["latency_ms"]["p50"] for r in runs)
        base = rps if base is None else base
        print(f"| {scenario} | {c} | {rps:.1f} | {p50:.1f} | {rps / base:.2f} |")
PY
