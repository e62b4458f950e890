#!/usr/bin/env bash
# The neighbours layer where the car ahead decides (docs/DIAGNOSIS.md, "Dense traffic"): a training
# split of dense traffic with the stationary windows kept, then the controlled pair of
# scripts/neighbors-experiment.sh (the same recipe with and without the layer) trained on it.
#   train: eight of the benchmark's generated networks with traffic lights, three times the
#          benchmark's demand, new trips (seed 102), 900 simulated s each, every window kept
#          (--min-travel 0: queues at red lights and behind slower cars stay in)
#   val:   the benchmark's validation split (unchanged)
#   test:  Berlin from the benchmark's own simulation, every window kept (the benchmark's test
#          split refuses windows that move less than 0.5 m; this one does not)
# No real-world network goes into training.
# Usage: scripts/dense-traffic-experiment.sh BENCH_DIR OUT_DIR
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (its networks and Berlin FCD are reused).
#   Env: BASE (model/weights/mmst-cpu-2026-12-18.mmst: the model before the layer) and every
#   setting of scripts/neighbors-experiment.sh (EPOCHS, STEPS, ANNEAL, JOBS, ONROAD, ...);
#   DATA_ONLY=1 stops after the splits (what scripts/train-mixed.sh needs); NET_DIR: the networks
#   (NAME.net.xml) from this folder instead of BENCH_DIR/sumo (e.g. the benchmark's networks rebuilt
#   with turnarounds, scripts/priority-junctions-experiment.sh), each copied beside its simulation.
# Writes OUT_DIR/bench (train/val/test), OUT_DIR/arms (the pair; the shipped model scored on the
# same windows; both arms on the benchmark's own test split in arms/std; report.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: dense-traffic-experiment.sh BENCH_DIR OUT_DIR}
out=${2:?usage: dense-traffic-experiment.sh BENCH_DIR OUT_DIR}
mmst=${MMST:-build/bin/mmst}
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
tools=$SUMO_HOME/tools
sumo_dir=$out/bench/sumo
mkdir -p "$sumo_dir"
net_dir=$bench/sumo
[[ -z "${NET_DIR:-}" ]] || net_dir=$sumo_dir  # the networks travel with their simulations (runs_lib.sh's mixed_train_args)
start=$(date +%s)

simulate() {  # simulate NAME PERIOD: the benchmark's network NAME, new trips every PERIOD s
  local name=$1 period=$2 seconds=900
  [[ -f "$sumo_dir/$name.fcd.xml.gz" ]] && return
  /usr/bin/python3 "$tools/randomTrips.py" -n "$net_dir/$name.net.xml" -o "$sumo_dir/$name.trips.xml" -e "$seconds" \
    -p "$period" --seed 102 --fringe-factor 5 --min-distance 200 --vehicle-class passenger >/dev/null 2>&1
  sumo -n "$net_dir/$name.net.xml" -r "$sumo_dir/$name.trips.xml" --step-length 0.5 --end "$((seconds + 300))" \
    --seed 102 --lanechange.duration 3 --ignore-route-errors --no-step-log --no-warnings --time-to-teleport 120 \
    --fcd-output "$sumo_dir/$name.part.fcd.xml.gz" >/dev/null 2>&1
  mv "$sumo_dir/$name.part.fcd.xml.gz" "$sumo_dir/$name.fcd.xml.gz"
}
# A third of each network's benchmark demand period (make-sumo-benchmark.sh), two at a time.
nets=(grid-a spider-a rand-a grid-c spider-c rand-b town-a town-d)
periods=(0.8 0.8 0.8 0.4 0.5 0.5 0.5 0.4)
for i in "${!nets[@]}"; do
  [[ -z "${NET_DIR:-}" ]] || cp "$NET_DIR/${nets[$i]}.net.xml" "$net_dir/"
  simulate "${nets[$i]}" "${periods[$i]}" &
  if (((i + 1) % 2 == 0)); then wait; fi
done
wait
sim_done=$(date +%s)

pairs() { for n in "$@"; do printf -- '--net %s --fcd %s ' "$net_dir/$n.net.xml" "$sumo_dir/$n.fcd.xml.gz"; done; }
if [[ ! -f "$out/bench/train/dataset.json" ]]; then
  rm -rf "$out/bench/train"
  # shellcheck disable=SC2046
  "$mmst" data sumo $(pairs "${nets[@]}") --stride-steps 6 --min-travel 0 --out "$out/bench/train" | tee "$out/bench/train.txt"
fi
[[ -e "$out/bench/val" ]] || ln -s "$(realpath "$bench/val")" "$out/bench/val"
if [[ ! -f "$out/bench/test/dataset.json" ]]; then
  rm -rf "$out/bench/test"
  "$mmst" data sumo --net "$SUMO_HOME/tools/game/DRT/osm.net.xml" --fcd "$bench/sumo/berlin.fcd.xml.gz" --stride-steps 10 \
    --min-travel 0 --out "$out/bench/test" | tee "$out/bench/test.txt"
fi
end=$(date +%s)
echo "simulation: $((sim_done - start)) s, datasets: $((end - sim_done)) s" | tee "$out/bench/timing.txt"
[[ -z "${DATA_ONLY:-}" ]] || exit 0
BASE=${BASE:-model/weights/mmst-cpu-2026-12-18.mmst} NO_REPORT=1 scripts/neighbors-experiment.sh "$out/bench" "$out/arms"

# The shipped model on the same windows, and both arms on the benchmark's own test split (the
# windows that move, as docs/RESULTS.md scores), then the report.
arms=$out/arms
score() {  # score NAME MODEL DATA OUT
  [[ -f "$4/$1-samples.json" ]] || "$mmst" eval --data "$3" --seed 7 --max-samples 0 --threads 2 --model "$2" --k 1,5,10 \
    --onroad "${ONROAD:-4}" --json "$4/$1-samples.json" --per-window "$4/$1-samples.jsonl" >/dev/null
  [[ -f "$4/$1-modes.json" ]] || "$mmst" eval --data "$3" --seed 7 --max-samples 0 --threads 2 --model "$2" --k 1,6 \
    --modes 200 --onroad "${ONROAD:-4}" --json "$4/$1-modes.json" --per-window "$4/$1-modes.jsonl" >/dev/null
}
score shipped "${SHIPPED:-model/weights/mmst-cpu.mmst}" "$out/bench/test" "$arms"
mkdir -p "$arms/std"
score shipped "${SHIPPED:-model/weights/mmst-cpu.mmst}" "$bench/test" "$arms/std"
for arm in control neighbors; do score "$arm" "$arms/$arm-annealed.mmst" "$bench/test" "$arms/std"; done
[[ -f "$arms/std/cv.json" ]] || "$mmst" eval --data "$bench/test" --baseline cv --k 1 --seed 7 --max-samples 0 \
  --json "$arms/std/cv.json" --per-window "$arms/std/cv.jsonl" >/dev/null
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 scripts/neighbors_report.py "$arms" "$machine" shipped >"$arms/report.md"
/usr/bin/python3 scripts/dense_report.py "$bench" "$arms" >>"$arms/report.md"
cat "$arms/report.md"
