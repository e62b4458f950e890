#!/usr/bin/env bash
# Builds the project's standard SUMO benchmark, reproducibly (every tool is seeded):
#   train: 19 generated networks: netgenerate grids, spiders and random networks of many kinds
#          (1-3 lanes, 8-19 m/s, traffic lights, priority, right-before-left and all-way-stop
#          junctions, turn lanes, irregular angles) and procedural towns of scripts/gen_city_net.py
#          (jittered lattices, curved roads, arterials, roundabouts); sidewalks and crossings on all
#   val:   grid and random networks with other seeds (unchanged, so validation stays comparable)
#   calib: two procedural towns with seeds no training network has (the modes' probability
#          temperature is fitted here: `mmst calibrate`, docs/DIAGNOSIS.md "Modes and their
#          probabilities"; netgenerate's validation networks calibrate real cities worse)
#   test:  the Berlin network shipped in sumo-tools (real OpenStreetMap geometry, held out)
# No real-world network goes into training.
# Usage: scripts/make-sumo-benchmark.sh OUT_DIR [SIM_SECONDS]   (default 600 simulated s per val and
#        test network; train networks run TRAIN_SIM_SECONDS, default 1200)
# Windows: 2 s history + 6 s future at 2 Hz; train every 3 s of a track, val/test every 5 s;
# windows in which a vehicle moves less than 0.5 m in 8.5 s (parked in a queue) are refused.
# Needs: sumo, sumo-tools (scripts/install-deps.sh) and a built build/bin/mmst.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: make-sumo-benchmark.sh OUT_DIR [SIM_SECONDS]}
sim_s=${2:-600}
train_sim_s=${TRAIN_SIM_SECONDS:-1200}
mmst=${MMST:-build/bin/mmst}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools
berlin=$tools/game/DRT/osm.net.xml
mkdir -p "$out/sumo"
start=$(date +%s)

common=(--sidewalks.guess --crossings.guess --no-turnarounds --junctions.corner-detail 5)
net() {  # net NAME SEED ARGS...   (netgenerate; 2 lanes unless ARGS give -L)
  local name=$1 seed=$2; shift 2
  local lanes=(--default.lanenumber 2)
  [[ " $* " == *" -L "* ]] && lanes=()
  netgenerate "${lanes[@]}" "$@" "${common[@]}" --seed "$seed" -o "$out/sumo/$name.net.xml" >/dev/null 2>&1
}
town() {  # town NAME SEED ARGS...   (scripts/gen_city_net.py, then netconvert)
  local name=$1 seed=$2; shift 2
  /usr/bin/python3 scripts/gen_city_net.py --seed "$seed" --prefix "$out/sumo/$name" "$@"
  netconvert -n "$out/sumo/$name.nod.xml" -e "$out/sumo/$name.edg.xml" --roundabouts.guess "${common[@]}" \
    -o "$out/sumo/$name.net.xml" >/dev/null 2>&1
}
simulate() {  # simulate NAME NET SEED PERIOD [SECONDS]
  local name=$1 netfile=$2 seed=$3 period=$4 seconds=${5:-$sim_s}
  /usr/bin/python3 "$tools/randomTrips.py" -n "$netfile" -o "$out/sumo/$name.trips.xml" -e "$seconds" -p "$period" \
    --seed "$seed" --fringe-factor 5 --min-distance 200 --vehicle-class passenger >/dev/null 2>&1
  sumo -n "$netfile" -r "$out/sumo/$name.trips.xml" --step-length 0.5 --end "$((seconds + 300))" --seed "$seed" \
    --lanechange.duration 3 --ignore-route-errors --no-step-log --no-warnings --time-to-teleport 120 \
    --fcd-output "$out/sumo/$name.fcd.xml.gz" >/dev/null 2>&1
}

# Train: name, demand period (s between departures), network.
train=()
add() { train+=("$1"); periods[$1]=$2; }
declare -A periods
net grid-a 11 --grid --grid.number 6 --grid.length 150 --tls.guess; add grid-a 2.5
net spider-a 12 --spider --spider.arm-number 7 --spider.circle-number 5 --spider.space-radius 120 --tls.guess; add spider-a 2.5
net rand-a 13 --rand --rand.iterations 120 --rand.min-distance 100 --rand.max-distance 250 --tls.guess; add rand-a 2.5
net grid-b 14 --grid --grid.x-number 8 --grid.y-number 5 --grid.x-length 100 --grid.y-length 200 -L 1 -S 11.1 \
  -j right_before_left; add grid-b 3.0
net grid-c 15 --grid --grid.number 5 --grid.length 220 -L 3 -S 16.7 --turn-lanes 1 --tls.guess; add grid-c 1.2
net grid-d 16 --grid --grid.number 7 --grid.length 90 -L 1 -S 8.3 -j priority --grid.attach-length 60; add grid-d 2.0
net grid-e 17 --grid --grid.x-number 4 --grid.y-number 9 --grid.length 160 -S 13.9 -j allway_stop; add grid-e 3.0
net spider-b 18 --spider --spider.arm-number 5 --spider.circle-number 4 --spider.space-radius 90 --spider.omit-center \
  -L 1 -j priority; add spider-b 2.5
net spider-c 19 --spider --spider.arm-number 9 --spider.circle-number 6 --spider.space-radius 150 -S 13.9 --tls.guess; add spider-c 1.5
net rand-b 31 --rand --rand.iterations 200 --rand.min-distance 80 --rand.max-distance 300 -L 3 --rand.random-lanenumber \
  --rand.random-priority --tls.guess; add rand-b 1.5
net rand-c 32 --rand --rand.grid --rand.iterations 150 --rand.min-distance 120 --rand.connectivity 0.8 -j priority; add rand-c 2.0
net rand-d 33 --rand --rand.iterations 150 --rand.min-distance 60 --rand.max-distance 200 --rand.min-angle 30 -L 1 \
  -S 11.1 -j right_before_left; add rand-d 2.5
town town-a 41 --nx 7 --ny 6 --spacing 120; add town-a 1.5
town town-b 42 --nx 9 --ny 5 --spacing 90 --curved 0.6; add town-b 2.0
town town-c 43 --nx 6 --ny 6 --spacing 170 --roundabouts 0.3; add town-c 1.5
town town-d 44 --nx 8 --ny 8 --spacing 100 --jitter 0.35 --drop 0.2; add town-d 1.2
town town-e 45 --nx 5 --ny 7 --spacing 140 --curved 0.8 --roundabouts 0.2; add town-e 2.0
town town-f 46 --nx 10 --ny 4 --spacing 110 --drop 0.05; add town-f 1.5
town town-g 47 --nx 6 --ny 5 --spacing 200 --jitter 0.15 --curved 0.3; add town-g 1.2
town town-v1 61 --nx 7 --ny 6 --spacing 130 --curved 0.5
town town-v2 62 --nx 8 --ny 5 --spacing 110 --roundabouts 0.2 --jitter 0.3
net grid-v 21 --grid --grid.x-number 5 --grid.y-number 4 --grid.length 130 --tls.guess
net rand-v 23 --rand --rand.iterations 100 --rand.min-distance 100 --rand.max-distance 250 --tls.guess
# Two simulations at a time (one per core); each is seeded, so the order does not matter.
i=0
for n in "${train[@]}"; do
  simulate "$n" "$out/sumo/$n.net.xml" 101 "${periods[$n]}" "$train_sim_s" &
  if ((++i % 2 == 0)); then wait; fi
done
for n in grid-v rand-v; do simulate "$n" "$out/sumo/$n.net.xml" 201 3.0 & done
wait
for n in town-v1 town-v2; do simulate "$n" "$out/sumo/$n.net.xml" 201 1.5 & done
wait
simulate berlin "$berlin" 301 1.5
sim_done=$(date +%s)

pairs() { for n in "$@"; do printf -- '--net %s --fcd %s ' "$out/sumo/$n.net.xml" "$out/sumo/$n.fcd.xml.gz"; done; }
rm -rf "$out/train" "$out/val" "$out/calib" "$out/test"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs "${train[@]}") --stride-steps 6 --min-travel 0.5 --out "$out/train" | tee "$out/train.txt"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs grid-v rand-v) --stride-steps 10 --min-travel 0.5 --out "$out/val" | tee "$out/val.txt"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs town-v1 town-v2) --stride-steps 10 --min-travel 0.5 --out "$out/calib" | tee "$out/calib.txt"
"$mmst" data sumo --net "$berlin" --fcd "$out/sumo/berlin.fcd.xml.gz" --stride-steps 10 --min-travel 0.5 --out "$out/test" | tee "$out/test.txt"
end=$(date +%s)
echo "simulation: $((sim_done - start)) s, datasets: $((end - sim_done)) s, total: $((end - start)) s" | tee "$out/timing.txt"
