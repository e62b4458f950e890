#!/usr/bin/env bash
# Builds the project's standard SUMO benchmark, reproducibly (every tool is seeded):
#   train: generated networks (grid, spider, random; 2 lanes, traffic lights, sidewalks, crossings)
#   val:   the same generators with other seeds
#   test:  the Berlin network shipped in sumo-tools (real OpenStreetMap geometry, held out)
# Usage: scripts/make-sumo-benchmark.sh OUT_DIR [SIM_SECONDS]   (default 600 simulated s per network)
# Windows: 2 s history + 6 s future at 2 Hz; train every 4 s of a track, val/test every 5 s;
# windows in which a vehicle moves less than 0.5 m in 8.5 s (parked in a queue) are refused.
# Needs: sumo, sumo-tools (scripts/install-deps.sh) and a built build/bin/mmst.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: make-sumo-benchmark.sh OUT_DIR [SIM_SECONDS]}
sim_s=${2:-600}
mmst=${MMST:-build/bin/mmst}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools
berlin=$tools/game/DRT/osm.net.xml
mkdir -p "$out/sumo"
start=$(date +%s)

common=(--default.lanenumber 2 --tls.guess --sidewalks.guess --crossings.guess --no-turnarounds --junctions.corner-detail 5)
net() {  # net NAME SEED ARGS...
  local name=$1 seed=$2; shift 2
  netgenerate "$@" "${common[@]}" --seed "$seed" -o "$out/sumo/$name.net.xml" >/dev/null 2>&1
}
simulate() {  # simulate NAME NET SEED PERIOD
  local name=$1 netfile=$2 seed=$3 period=$4
  /usr/bin/python3 "$tools/randomTrips.py" -n "$netfile" -o "$out/sumo/$name.trips.xml" -e "$sim_s" -p "$period" \
    --seed "$seed" --fringe-factor 5 --min-distance 200 --vehicle-class passenger >/dev/null 2>&1
  sumo -n "$netfile" -r "$out/sumo/$name.trips.xml" --step-length 0.5 --end "$((sim_s + 300))" --seed "$seed" \
    --lanechange.duration 3 --ignore-route-errors --no-step-log --no-warnings --time-to-teleport 120 \
    --fcd-output "$out/sumo/$name.fcd.xml.gz" >/dev/null 2>&1
}

net grid-a 11 --grid --grid.number 6 --grid.length 150
net spider-a 12 --spider --spider.arm-number 7 --spider.circle-number 5 --spider.space-radius 120
net rand-a 13 --rand --rand.iterations 120 --rand.min-distance 100 --rand.max-distance 250
net grid-v 21 --grid --grid.x-number 5 --grid.y-number 4 --grid.length 130
net rand-v 23 --rand --rand.iterations 100 --rand.min-distance 100 --rand.max-distance 250
for n in grid-a spider-a rand-a; do simulate "$n" "$out/sumo/$n.net.xml" 101 2.5; done
for n in grid-v rand-v; do simulate "$n" "$out/sumo/$n.net.xml" 201 3.0; done
simulate berlin "$berlin" 301 1.5
sim_done=$(date +%s)

pairs() { for n in "$@"; do printf -- '--net %s --fcd %s ' "$out/sumo/$n.net.xml" "$out/sumo/$n.fcd.xml.gz"; done; }
rm -rf "$out/train" "$out/val" "$out/test"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs grid-a spider-a rand-a) --stride-steps 8 --min-travel 0.5 --out "$out/train" | tee "$out/train.txt"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs grid-v rand-v) --stride-steps 10 --min-travel 0.5 --out "$out/val" | tee "$out/val.txt"
"$mmst" data sumo --net "$berlin" --fcd "$out/sumo/berlin.fcd.xml.gz" --stride-steps 10 --min-travel 0.5 --out "$out/test" | tee "$out/test.txt"
end=$(date +%s)
echo "simulation: $((sim_done - start)) s, datasets: $((end - sim_done)) s, total: $((end - start)) s" | tee "$out/timing.txt"
