# Sourced by the shell tests (tests/*_test.sh) before anything else: strict mode, a work folder
# removed at exit, the server a test starts (`server=$!`, stopped with SIGTERM at exit) and any
# other processes it starts (`pids+=($!)`), `fail`, and a free loopback port. A test that must
# stop its server otherwise redefines `cleanup`.
set -euo pipefail
work=$(mktemp -d)
server=""
pids=()
cleanup() {
  if [[ -n "$server" ]]; then kill -TERM "$server" 2>/dev/null && { wait "$server" 2>/dev/null || true; }; fi
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  if ((${#pids[@]})); then wait 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
