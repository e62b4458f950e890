#!/usr/bin/env bash
# Runs a data-parallel training group of N ranks on this machine: N copies of the same
# `mmst train ...` command, told their rank through the launchers' environment (WORLD_SIZE, RANK,
# MASTER_ADDR=127.0.0.1, MASTER_PORT), each with its own LibTorch thread(s). Rank 0 writes the
# checkpoint and the log; every rank's output goes to OUT.rankR.log beside --out. When one rank
# fails the others end on their own (they name it) within the group timeout; this script then
# stops whatever is left and exits non-zero.
# Usage: train-group.sh N [--port P] -- MMST_BINARY train ARGS...   (ARGS must include --out FILE)
set -euo pipefail
usage() { echo "usage: $0 N [--port P] -- MMST_BINARY train ARGS..." >&2; exit 2; }
[[ $# -ge 3 ]] || usage
n=$1; shift
[[ "$n" =~ ^[1-9][0-9]*$ ]] || usage
port=""
if [[ "$1" == "--port" ]]; then port=$2; shift 2; fi
[[ "$1" == "--" ]] || usage
shift
if [[ -z "$port" ]]; then
  port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
fi
out=""
args=("$@")
for ((i = 0; i < ${#args[@]}; ++i)); do [[ "${args[i]}" == "--out" ]] && out=${args[i + 1]:-}; done
[[ -n "$out" ]] || { echo "$0: the train command needs --out FILE" >&2; exit 2; }

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
for ((r = 0; r < n; ++r)); do
  WORLD_SIZE=$n RANK=$r MASTER_ADDR=127.0.0.1 MASTER_PORT=$port "$@" >"$out.rank$r.log" 2>&1 &
  pids+=($!)
done
status=0
for ((r = 0; r < n; ++r)); do
  if ! wait "${pids[r]}"; then
    status=1
    echo "train-group: rank $r failed: $(grep -a 'mmst train:' "$out.rank$r.log" | tail -1)" >&2
  fi
done
trap - EXIT
[[ $status -eq 0 ]] && echo "train-group: $n ranks done; rank 0 wrote $out (logs: $out.rank*.log)"
exit $status
