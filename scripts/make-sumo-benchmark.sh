#!/usr/bin/env bash
# Builds the project's standard SUMO benchmark, reproducibly (every tool is seeded):
#   train: 19 generated networks: netgenerate grids, spiders and random networks of many kinds
#          (1-3 lanes, 8-19 m/s, traffic lights, priority, right-before-left and all-way-stop
#          junctions, turn lanes, irregular angles) and procedural towns of scripts/gen_city_net.py
#          (jittered lattices, curved roads, arterials, roundabouts); sidewalks and crossings on all
#   val:   grid and random networks with other seeds (unchanged, so validation stays comparable)
#   calib: two procedural towns with seeds no training network has (the modes' spread and probability
#          temperature are fitted here: `mmst calibrate`, docs/DIAGNOSIS.md "Modes and their
#          probabilities"; netgenerate's validation networks calibrate real cities worse)
#   calib-all: the same towns' windows with the standing ones kept (--min-travel 0), where the
#          temperature is fitted (`mmst calibrate --temperature-data`: a server is asked about
#          standing cars too; docs/DIAGNOSIS.md "Calibrating on every window")
#   test:  the Berlin network shipped in sumo-tools (real OpenStreetMap geometry, held out)
# No real-world network goes into training.
# Usage: scripts/make-sumo-benchmark.sh OUT_DIR [SIM_SECONDS]   (default 600 simulated s per val and
#        test network; train networks run TRAIN_SIM_SECONDS, default 1200)
# Windows: 2 s history + 6 s future at 2 Hz; train every 3 s of a track, val/test every 5 s;
# windows in which a vehicle moves less than 0.5 m in 8.5 s (parked in a queue) are refused, but in calib-all.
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

# shellcheck source=scripts/sumo_lib.sh
source scripts/sumo_lib.sh

training_networks
calib_networks
net grid-v 21 --grid --grid.x-number 5 --grid.y-number 4 --grid.length 130 --tls.guess
net rand-v 23 --rand --rand.iterations 100 --rand.min-distance 100 --rand.max-distance 250 --tls.guess
simulate_training "$train_sim_s"
for n in grid-v rand-v; do simulate "$n" "$out/sumo/$n.net.xml" 201 3.0 & done
wait
simulate_calib
simulate berlin "$berlin" 301 1.5
sim_done=$(date +%s)

rm -rf "$out/train" "$out/val" "$out/calib" "$out/calib-all" "$out/test"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs "${train[@]}") --stride-steps 6 --min-travel 0.5 --out "$out/train" | tee "$out/train.txt"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs grid-v rand-v) --stride-steps 10 --min-travel 0.5 --out "$out/val" | tee "$out/val.txt"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs town-v1 town-v2) --stride-steps 10 --min-travel 0.5 --out "$out/calib" | tee "$out/calib.txt"
# shellcheck disable=SC2046
"$mmst" data sumo $(pairs town-v1 town-v2) --stride-steps 10 --min-travel 0 --out "$out/calib-all" | tee "$out/calib-all.txt"
"$mmst" data sumo --net "$berlin" --fcd "$out/sumo/berlin.fcd.xml.gz" --stride-steps 10 --min-travel 0.5 --out "$out/test" | tee "$out/test.txt"
end=$(date +%s)
echo "simulation: $((sim_done - start)) s, datasets: $((end - sim_done)) s, total: $((end - start)) s" | tee "$out/timing.txt"
