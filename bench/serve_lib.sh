# Sourced by the benchmarks that alternate servers: start one mmst-server on loopback, wait until
# it answers, stop it; or a whole round (load_args, load_round). Sets $bin (build/bin), $out (OUT_DIR, else a
# temporary folder: the reports) and $port (a random one) for them.
bin=build/bin
out=${OUT_DIR:-$(mktemp -d)}
mkdir -p "$out"
port=$((20000 + RANDOM % 20000))
server=
trap '[ -n "$server" ] && kill -TERM "$server" 2>/dev/null || true' EXIT
serve_start() {  # serve_start LOG_NAME SERVER_ARGS...: the server, answering GetModelInfo
  local log="$out/server-$1.log"
  shift
  "$bin/mmst-server" --host 127.0.0.1 --port "$port" --metrics-port 0 "$@" >"$log" 2>&1 &
  server=$!
  for _ in $(seq 1 300); do
    "$bin/mmst-client" info --target "127.0.0.1:$port" --deadline-ms 300 --attempts 1 >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  echo "server did not start (log: $log)" >&2
  exit 1
}
serve_stop() {
  kill -TERM "$server"
  wait "$server" || true
  server=
}
load_args() {  # load_args DEFAULT_SECONDS [CONCURRENCY] [K] [ROUNDS] [SECONDS]: one load of the rounds
  concurrency=${2:-16} k=${3:-100} rounds=${4:-3} seconds=${5:-$1}
}
load_round() {  # load_round NAME ROUND SERVER_ARGS... [-- LOAD_ARGS...]: a fresh server (WORKERS
  # workers where set), one closed-loop mmst-load run of $concurrency callers, $k and $seconds,
  # its report in $out/NAME-ROUND.json, the server stopped
  local name=$1 round=$2
  shift 2
  local server_args=()
  while (($#)) && [[ $1 != -- ]]; do server_args+=("$1"); shift; done
  (($#)) && shift
  serve_start "$name-$round" "${server_args[@]}" ${WORKERS:+--workers $WORKERS}
  "$bin/mmst-load" --target "127.0.0.1:$port" --concurrency "$concurrency" --duration "$seconds" --k "$k" \
    --deadline-ms 10000 "$@" --json "$out/$name-$round.json" >/dev/null
  serve_stop
}
