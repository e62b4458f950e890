#!/usr/bin/env bash
# Where a request's time goes on the served path: mmst-server (shipped model, today's defaults)
# under mmst-load at each concurrency given (closed loop on loopback, the load tester on the same
# cores), its stage histograms read from /metrics before and after each run and the server's CPU
# time from /proc; then the model's FLOP/s on that path against the same machine's 2-thread sgemm
# (model_bench BM_Sgemm, run after the load). request_profile_report.py prints the table.
# Usage: bench/request_profile.sh [K] [SECONDS] [CONCURRENCY...]   (defaults 100 10 1 16)
# Env: OUT_DIR (reports; default a temporary folder), SERVER_ARGS (more mmst-server flags).
set -euo pipefail
cd "$(dirname "$0")/.."
k=${1:-100}
seconds=${2:-10}
shift $(( $# > 2 ? 2 : $# ))
levels=${*:-1 16}
. bench/serve_lib.sh  # bin, out (OUT_DIR or a temporary folder), port, serve_start / serve_stop
metrics_port=$((port + 1))
serve_start profile --metrics-port "$metrics_port" ${SERVER_ARGS:-}  # the later --metrics-port wins
"$bin/mmst-client" info --target "127.0.0.1:$port" >"$out/info.json"
snapshot() {  # snapshot NAME: /metrics and the server's CPU seconds
  /usr/bin/python3 - "$metrics_port" "$server" "$out/$1" <<'PY'
import json, os, sys, urllib.request
port, pid, path = sys.argv[1], sys.argv[2], sys.argv[3]
text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10).read().decode()
fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
cpu = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime
open(path + ".metrics", "w").write(text)
json.dump({"cpu_s": cpu}, open(path + ".json", "w"))
PY
}
# One warm-up run, not reported.
"$bin/mmst-load" --target "127.0.0.1:$port" --concurrency 4 --duration 3 --k "$k" --deadline-ms 10000 >/dev/null
for c in $levels; do
  snapshot "before-c$c"
  "$bin/mmst-load" --target "127.0.0.1:$port" --concurrency "$c" --duration "$seconds" --k "$k" \
    --deadline-ms 10000 --json "$out/load-c$c.json" >/dev/null
  snapshot "after-c$c"
done
serve_stop
MMST_BENCH_THREADS=2 "$bin/model_bench" --benchmark_filter=BM_Sgemm --benchmark_repetitions=3 \
  --benchmark_report_aggregates_only=true --benchmark_format=json >"$out/sgemm.json" 2>/dev/null
"$bin/mmst" info --model model/weights/mmst-cpu.mmst --json >"$out/model.json"
/usr/bin/python3 bench/request_profile_report.py "$out" "$k" $levels
