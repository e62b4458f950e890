#!/usr/bin/env bash
# The closed-loop figures of docs/SIM.md: SUMO's Berlin network (sumo-tools, the benchmark's held-out
# test city) with random trips, simulated for 10 minutes at 2 Hz by mmst-sim against a local
# mmst-server serving the shipped default model (or MODEL=...), k = 10: once with k samples, once
# with k weighted modes of MODES draws (default 200; MODES=0: samples only).
# Usage: scripts/sim-berlin.sh [WORK_DIR] [SIM_SECONDS]   Needs a built build/bin.
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/tmp/mmst-sim-berlin}
seconds=${2:-600}
modes=${MODES:-200}
model=${MODEL:-model/weights/mmst-cpu.mmst}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
net=$SUMO_HOME/tools/game/DRT/osm.net.xml
mkdir -p "$work"
/usr/bin/python3 "$SUMO_HOME/tools/randomTrips.py" -n "$net" -o "$work/berlin.trips.xml" -e "$seconds" -p 1.5 \
  --seed 301 --fringe-factor 5 --min-distance 200 --vehicle-class passenger >/dev/null 2>&1
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
build/bin/mmst-server --model "$model" --host 127.0.0.1 --port "$port" --metrics-port 0 >"$work/server.log" 2>&1 &
server=$!
trap 'kill -TERM $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 1 300); do grep -q "serving" "$work/server.log" && break; sleep 0.1; done
cmd=(build/bin/mmst-sim --net "$net" --routes "$work/berlin.trips.xml" --sumo-seed 301 --target "127.0.0.1:$port"
     --seconds "$seconds" --k 10 --seed 1 --deadline-ms 5000 --json "$work/berlin-sim.json" --png-every 400
     --png-dir "$work/png")
echo "${cmd[*]}" >"$work/command.txt"
"${cmd[@]}" >/dev/null
report=("$work/berlin-sim.json" "$0 $*")
if ((modes > 0)); then
  build/bin/mmst-sim --net "$net" --routes "$work/berlin.trips.xml" --sumo-seed 301 --target "127.0.0.1:$port" \
    --seconds "$seconds" --k 10 --modes "$modes" --seed 1 --deadline-ms 5000 --json "$work/berlin-sim-modes.json" >/dev/null
  report+=("$work/berlin-sim-modes.json")
fi
/usr/bin/python3 scripts/sim_report.py "${report[@]}" >docs/SIM.md
echo "wrote docs/SIM.md (pictures in $work/png)"
