#!/usr/bin/env bash
# Model versions that change while calls go on (docs/RELIABILITY.md, "Model reload"), on one
# mmst-server serving a model repository:
#   1. reload under load: mmst-load at concurrency CONCURRENCY for DURATION s while a new version
#      of the shipped model is dropped into the repository 5 times (a staging folder renamed into
#      place), then a corrupt one: failed calls, which versions answered, the time from each drop
#      to its first answer, and p99 of the calls started within SWAP_WINDOW s after a drop against
#      the calls started outside any;
#   2. memory: 20 load / unload cycles (SIGHUP, no polling): RSS after each;
#   3. two models side by side (the shipped one and mmst-cpu-faithful.mmst), each with its own
#      mmst-load for 30 s: every call answered by the model it named, the mean batch size, and
#      each one's throughput against the same load on it alone.
# Usage: bench/model_reload.sh OUT_DIR
# Env: BIN (build/bin), MODEL (model/weights/mmst-cpu.mmst), FAITHFUL (model/weights/mmst-cpu-faithful.mmst),
#      DURATION (60), CONCURRENCY (16), K (10), POLL_S (1), SWAP_WINDOW (3), WORKERS (0: every CPU).
# Writes OUT_DIR/*.csv, *.json, *.log and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: bench/model_reload.sh OUT_DIR}
bin=${BIN:-build/bin} model=${MODEL:-model/weights/mmst-cpu.mmst} faithful=${FAITHFUL:-model/weights/mmst-cpu-faithful.mmst}
duration=${DURATION:-60} concurrency=${CONCURRENCY:-16} k=${K:-10} poll=${POLL_S:-1} window=${SWAP_WINDOW:-3}
workers=${WORKERS:-0}
mkdir -p "$out"
out=$(realpath "$out")
repo=$(mktemp -d)
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
metrics_port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
server=
cleanup() {
  [[ -n "$server" ]] && kill -TERM "$server" 2>/dev/null
  rm -rf "$repo"
}
trap cleanup EXIT
put() {  # put NAME VERSION CHECKPOINT [TRUNCATE_BYTES]: staged, then renamed into place
  mkdir -p "$repo/$1/.$2"
  cp "$3" "$repo/$1/.$2/model.mmst"
  [[ -n "${4:-}" ]] && truncate -s "$4" "$repo/$1/.$2/model.mmst"
  mv "$repo/$1/.$2" "$repo/$1/$2"
  date +%s.%N
}
start() {  # start LOG ARGS...
  local log=$1
  shift
  "$bin/mmst-server" --host 127.0.0.1 --port "$port" --metrics-port "$metrics_port" --workers "$workers" \
    --model-repository "$repo" "$@" >"$out/$log" 2>&1 &
  server=$!
  for _ in $(seq 1 300); do
    [[ $("$bin/mmst-client" health --target "127.0.0.1:$port" --deadline-ms 300 2>/dev/null) == SERVING ]] && return 0
    sleep 0.2
  done
  echo "server did not start ($out/$log)" >&2
  exit 1
}
stop() {
  kill -TERM "$server"
  wait "$server" || true
  server=
}
load() {  # load NAME SECONDS ARGS...
  local name=$1 seconds=$2
  shift 2
  "$bin/mmst-load" --target "127.0.0.1:$port" --concurrency "$concurrency" --duration "$seconds" --k "$k" \
    --deadline-ms 10000 --json "$out/$name.json" --calls "$out/$name.csv" "$@" >"$out/$name.txt"
}

# 1. Reload under load.
put mmst 1 "$model" >/dev/null
start reload-server.log --repository-poll-s "$poll"
load reload "$duration" &
loader=$!
t0=$(date +%s.%N)
: >"$out/drops.csv"
gap=$(awk -v d="$duration" 'BEGIN { printf "%.3f", d / 7 }')
for v in 2 3 4 5 6; do
  sleep "$gap"
  echo "$v,$(put mmst "$v" "$model"),ok" >>"$out/drops.csv"
done
sleep "$gap"
echo "7,$(put mmst 7 "$model" $(($(stat -c %s "$model") / 2))),corrupt" >>"$out/drops.csv"
wait "$loader"
curl -sf "http://127.0.0.1:$metrics_port/metrics" >"$out/reload-metrics.txt"
"$bin/mmst-client" models --target "127.0.0.1:$port" >"$out/reload-models.json"
stop
echo "$t0" >"$out/reload-start.txt"

# 2. Memory over 20 load / unload cycles.
rm -rf "${repo:?}"/*
put mmst 1 "$model" >/dev/null
start memory-server.log --repository-poll-s 0
: >"$out/memory.csv"
for cycle in $(seq 2 21); do
  put mmst "$cycle" "$model" >/dev/null
  kill -HUP "$server"
  for _ in $(seq 1 300); do
    "$bin/mmst-client" models --target "127.0.0.1:$port" >"$out/models.tmp" 2>/dev/null || true
    [[ $(grep -c '"version"' "$out/models.tmp") -eq 1 ]] && grep -q "\"version\": \"$cycle\"" "$out/models.tmp" && break
    sleep 0.1
  done
  "$bin/mmst-client" predict --target "127.0.0.1:$port" --request client/examples/request.json --k 4 >/dev/null
  echo "$((cycle - 1)),$(awk '/VmRSS/ { print $2 }' "/proc/$server/status")" >>"$out/memory.csv"
done
rm -f "$out/models.tmp"
stop

# 3. Two models side by side, then each alone under the same load.
rm -rf "${repo:?}"/*
put mmst 1 "$model" >/dev/null
put faithful 1 "$faithful" >/dev/null
echo '{"default_model": "mmst"}' >"$repo/repository.json"
start pair-server.log --repository-poll-s 0
load pair-mmst 30 --model-name mmst &
a=$!
load pair-faithful 30 --model-name faithful &
b=$!
wait "$a" "$b"
curl -sf "http://127.0.0.1:$metrics_port/metrics" >"$out/pair-metrics.txt"
load alone-mmst 30 --model-name mmst
load alone-faithful 30 --model-name faithful
stop

machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 bench/model_reload_report.py "$out" "$machine" "$window" >"$out/report.md"
cat "$out/report.md"
