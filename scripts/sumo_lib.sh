# shellcheck shell=bash disable=SC2154  # out, sim_s and tools come from the caller
# Sourced by the scripts that build SUMO networks and simulate them (scripts/make-sumo-benchmark.sh,
# scripts/priority-junctions-experiment.sh, scripts/train-turnarounds.sh). Needs from its caller: `out` (networks and simulations
# go to $out/sumo), `sim_s` (the default simulated seconds) and `tools` ($SUMO_HOME/tools).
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
with_sidewalks() {  # with_sidewalks NET OUT: NET with a sidewalk (and its crossings) on every road that has none, up to
  # max_speed (20 m/s unless the caller sets it: above every generated road); its roads, lanes and connections
  # kept as loaded; the corner detail the benchmark's
  netconvert -s "$1" --sidewalks.guess --sidewalks.guess.max-speed "${max_speed:-20}" --crossings.guess \
    --junctions.corner-detail 5 -o "$2" >/dev/null 2>&1
}
allow_turnarounds() {  # SUMO's default: a turnaround at every junction (the benchmark builds without)
  local kept=() flag
  for flag in "${common[@]}"; do [[ "$flag" == --no-turnarounds ]] || kept+=("$flag"); done
  common=("${kept[@]}")
}
# A procedural town of short, bent links and few signals, as a real city's side streets; its
# junctions' kinds drawn by `weights` (the caller's, else mostly priority junctions).
priority_town() {  # priority_town NAME SEED NX NY SPACING_M
  town "$1" "$2" --nx "$3" --ny "$4" --spacing "$5" --jitter 0.35 --drop 0.2 --curved 0.5 \
    --roundabouts 0.05 --junction-weights "${weights:-0.08,0.72,0.15,0.05}"
}
# A procedural town whose junctions come every few tens of metres (lattice spacing SPACING_M, no
# roundabouts), most of them priority junctions, as a real city's side streets along its main roads.
close_town() {  # close_town NAME SEED NX NY SPACING_M
  town "$1" "$2" --nx "$3" --ny "$4" --spacing "$5" --jitter 0.25 --drop 0.3 --curved 0.3 --roundabouts 0 \
    --junction-weights 0.05,0.8,0.1,0.05
}
# A procedural town of main streets as a real city's: single-lane through roads (mostly; some two) at
# the urban 50 km/h (13.9 m/s) with priority over single-lane 30 km/h side streets (and some 50) that
# join them every few tens of metres (lattice spacing SPACING_M, many links dropped so that many
# junctions are T-junctions), almost all of them priority junctions, no roundabouts.
main_street_town() {  # main_street_town NAME SEED NX NY SPACING_M
  town "$1" "$2" --nx "$3" --ny "$4" --spacing "$5" --jitter 0.2 --drop 0.35 --curved 0.3 --roundabouts 0 \
    --junction-weights 0.04,0.88,0.04,0.04 --arterial-lanes 1,1,1,2 --arterial-speeds 13.9 \
    --side-lanes 1 --side-speeds 8.3,8.3,13.9
}
town_seeds="101 102 103 104"
simulate_seeds() {  # simulate_seeds NAME...: each network $out/sumo/NAME.net.xml simulated with each of
  # town_seeds (NAME-SEED), 1,200 s of trips every 1.5 s, two at a time: four runs, so a town weighs more than its size
  local i=0 name seed
  for name in "$@"; do
    for seed in $town_seeds; do
      simulate "$name-$seed" "$out/sumo/$name.net.xml" "$seed" 1.5 1200 &
      if ((++i % 2 == 0)); then wait; fi
    done
  done
  wait
}
seeds_pairs() {  # seeds_pairs NAME...: the --net/--fcd arguments of simulate_seeds' runs, one a line
  local name seed
  for name in "$@"; do for seed in $town_seeds; do
    printf -- '--net\n%s\n--fcd\n%s\n' "$out/sumo/$name.net.xml" "$out/sumo/$name-$seed.fcd.xml.gz"
  done; done
}
simulate() {  # simulate NAME NET SEED PERIOD [SECONDS]
  local name=$1 netfile=$2 seed=$3 period=$4 seconds=${5:-$sim_s}
  /usr/bin/python3 "$tools/randomTrips.py" -n "$netfile" -o "$out/sumo/$name.trips.xml" -e "$seconds" -p "$period" \
    --seed "$seed" --fringe-factor 5 --min-distance 200 --vehicle-class passenger >/dev/null 2>&1
  sumo -n "$netfile" -r "$out/sumo/$name.trips.xml" --step-length 0.5 --end "$((seconds + 300))" --seed "$seed" \
    --lanechange.duration 3 --ignore-route-errors --no-step-log --no-warnings --time-to-teleport 120 \
    --fcd-output "$out/sumo/$name.fcd.xml.gz" >/dev/null 2>&1
}

training_networks() {  # the benchmark's 19 training networks; sets `train` (their names) and `periods` (their demand)
  train=()
  declare -gA periods=()
  add() { train+=("$1"); periods[$1]=$2; }  # add NAME PERIOD: s between departures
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
}
simulate_training() {  # simulate_training SECONDS: each training network, two at a time (one per core; each is seeded)
  local i=0 n
  for n in "${train[@]}"; do
    simulate "$n" "$out/sumo/$n.net.xml" 101 "${periods[$n]}" "$1" &
    if ((++i % 2 == 0)); then wait; fi
  done
  wait
}
calib_networks() {  # the calib split's two held-out towns (seeds no training network has)
  town town-v1 61 --nx 7 --ny 6 --spacing 130 --curved 0.5
  town town-v2 62 --nx 8 --ny 5 --spacing 110 --roundabouts 0.2 --jitter 0.3
}
simulate_calib() {  # their traffic (SIM_S seconds, as validation's)
  local n
  for n in town-v1 town-v2; do simulate "$n" "$out/sumo/$n.net.xml" 201 1.5 & done
  wait
}
pairs() {  # pairs NAME...: `mmst data sumo`'s --net / --fcd of each network NAME in $out/sumo
  local n
  for n in "$@"; do printf -- '--net %s --fcd %s ' "$out/sumo/$n.net.xml" "$out/sumo/$n.fcd.xml.gz"; done
}
