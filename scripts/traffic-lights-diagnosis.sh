#!/usr/bin/env bash
# What a traffic light's state could tell the model (docs/DIAGNOSIS.md, "Traffic lights"): reruns
# the benchmark's Berlin simulation with the same trips and seed, saving every light's state at
# every step (SUMO's SaveTLSStates; the vehicles' tracks come out byte-equal, checked), and splits
# evaluated windows by the light ahead of the vehicle at t (scripts/traffic_lights_report.py).
# Usage: scripts/traffic-lights-diagnosis.sh BENCH_DIR OUT_DIR REPORT_DIR...
#   BENCH_DIR: scripts/make-sumo-benchmark.sh output (its sumo/berlin.* files).
#   REPORT_DIR: each holds a --k 1,6 --modes 200 run's per-window JSONL and constant velocity's over
#   the same windows: MODES (modes6-onroad, as scripts/shipped-report.sh names it) and cv .jsonl.
# Env: MODES (modes6-onroad), AHEAD (80: a light counts within this many m of the lane's end).
# Writes OUT_DIR/tls.xml, OUT_DIR/berlin.fcd.xml.gz and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: traffic-lights-diagnosis.sh BENCH_DIR OUT_DIR REPORT_DIR...}
out=${2:?usage: traffic-lights-diagnosis.sh BENCH_DIR OUT_DIR REPORT_DIR...}
shift 2
(($#)) || { echo "traffic-lights-diagnosis.sh: name at least one REPORT_DIR" >&2; exit 2; }
export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
berlin=$SUMO_HOME/tools/game/DRT/osm.net.xml
mkdir -p "$out"
out=$(cd "$out" && pwd)
echo '<additional><timedEvent type="SaveTLSStates" dest="tls.xml"/></additional>' >"$out/tls.add.xml"
# The benchmark's own simulate() for its test network (scripts/make-sumo-benchmark.sh: seed 301,
# 600 s of trips and 300 s more), plus the light states.
(cd "$out" && sumo -n "$berlin" -r "$bench/sumo/berlin.trips.xml" --step-length 0.5 --end 900 --seed 301 \
  --lanechange.duration 3 --ignore-route-errors --no-step-log --no-warnings --time-to-teleport 120 \
  -a tls.add.xml --fcd-output berlin.fcd.xml.gz >/dev/null 2>&1)
tracks() { zcat "$1" | sed -n '/<timestep/,$p' | md5sum; }
if [[ "$(tracks "$out/berlin.fcd.xml.gz")" != "$(tracks "$bench/sumo/berlin.fcd.xml.gz")" ]]; then
  echo "traffic-lights-diagnosis.sh: the rerun's tracks differ from $bench/sumo/berlin.fcd.xml.gz" >&2
  exit 1
fi
{
  echo "Berlin ($bench), light states from a rerun of its simulation; $(nproc) cores, $(date -u +%Y-%m-%d)"
  for report in "$@"; do
    echo
    /usr/bin/python3 scripts/traffic_lights_report.py "$berlin" "$out/berlin.fcd.xml.gz" "$out/tls.xml" \
      "$report/${MODES:-modes6-onroad}.jsonl" "$report/cv.jsonl" --ahead "${AHEAD:-80}" --title "$report"
  done
} >"$out/report.md"
cat "$out/report.md"
