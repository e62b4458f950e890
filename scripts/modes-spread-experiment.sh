#!/usr/bin/env bash
# The spread of the draws the modes are clustered from (docs/DIAGNOSIS.md, "The modes' spread"):
# MODEL's six modes of 200 draws, as served (on-road preference ONROAD, seed 7), with the draws made
# at z ~ N(0, s^2 I) for each s of SCALES (`mmst eval --mode-latent-scale`), on the calib split
# (where `mmst calibrate` chooses s: the least minFDE_6) and on the Berlin test split; and each
# cluster's trajectory as its members' point-wise median instead of their mean (--mode-centre) at
# s = 1 and at the checkpoint's fitted s, and more draws (DRAWS) at the fitted s. Probabilities at
# the checkpoint's temperature.
# Then where the error lies (docs/DIAGNOSIS.md, "Where Berlin's error lies"): minFDE_6 of each s by
# the speed at t, with a spread chosen per speed bucket on the calib towns against the checkpoint's
# one (spread_by_speed_report.py), and the six modes' final error at the fitted spread along and
# across the truth's travel, by speed, the truth's turn, the next junction and the road's speed
# limit, read from the SUMO network and tracks each window came from (error_decomposition_report.py).
# With EVERY (a Berlin split of every window, scripts/dense-traffic-experiment.sh's bench/test): one
# temperature for the windows that move and the queued ones (finding 39): the calib towns' every
# window (built from BENCH_DIR/sumo) calibrated at the checkpoint's spread, and the top mode's ECE
# on both Berlin splits at the checkpoint's T, that fitted T and T = 1.2.
# Usage: scripts/modes-spread-experiment.sh BENCH_DIR OUT_DIR [MODEL]   (default model/weights/mmst-cpu.mmst)
#   Env: SCALES ("0.8 1 1.1 1.2 1.25 1.3 1.4 1.5 1.75 2 2.5"; the checkpoint's fitted s among them), DRAWS ("400 1000"), ONROAD (4), PRECISION (fp32: the generator's arithmetic
#   of docs/RESULTS.md's figures), THREADS (2), MMST (build/bin/mmst).
# Writes OUT_DIR/{calib,test}-*.json, the per-window OUT_DIR/{calib,test}-{mean-S,cv}.jsonl and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:?usage: modes-spread-experiment.sh BENCH_DIR OUT_DIR [MODEL]}
out=${2:?usage: modes-spread-experiment.sh BENCH_DIR OUT_DIR [MODEL]}
model=${3:-model/weights/mmst-cpu.mmst}
mmst=${MMST:-build/bin/mmst}
mkdir -p "$out"
run() {  # run SPLIT NAME ARGS...   (DRAWS_NOW: the draws, 200 unless set; PER_WINDOW=1: one JSON line per window too)
  local split=$1 name=$2 lines=(); shift 2
  [[ -n "${PER_WINDOW:-}" ]] && lines=(--per-window "$out/$split-$name.jsonl")
  [[ -f "$out/$split-$name.json" && "$out/$split-$name.json" -nt "$model" ]] \
    && [[ -z "${PER_WINDOW:-}" || -f "$out/$split-$name.jsonl" ]] && return
  "$mmst" eval --model "$model" --data "$bench/$split" --k 1,6 --modes "${DRAWS_NOW:-200}" --seed 7 --onroad "${ONROAD:-4}" \
    --max-samples 0 --generator-precision "${PRECISION:-fp32}" --threads "${THREADS:-2}" \
    --json "$out/$split-$name.json" "${lines[@]}" "$@" >/dev/null 2>&1
}
for split in calib test; do
  for s in ${SCALES:-0.8 1 1.1 1.2 1.25 1.3 1.4 1.5 1.75 2 2.5}; do PER_WINDOW=1 run "$split" "mean-$s" --mode-latent-scale "$s"; done
  run "$split" median-1 --mode-latent-scale 1 --mode-centre median
  run "$split" median-fitted --mode-centre median
  for n in ${DRAWS:-400 1000}; do DRAWS_NOW=$n run "$split" "draws-$n"; done  # more draws, the fitted spread
  [[ -f "$out/$split-cv.jsonl" ]] || "$mmst" eval --baseline cv --data "$bench/$split" --k 1 --max-samples 0 \
    --json "$out/$split-cv.json" --per-window "$out/$split-cv.jsonl" >/dev/null 2>&1
done
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 - "$out" "$model" "$machine" >"$out/report.md" <<'PY'
import json, sys
from pathlib import Path
out, model, machine = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
first = json.loads(next(out.glob("calib-mean-*.json")).read_text())
print(f"Model `{model}`, six modes of 200 draws as served (on-road preference {first['onroadCandidates']}, seed 7, "
      f"{first['generatorPrecision']} generator, T = {first['modeTemperature']:.2f}); machine: {machine}.\n")
print("| split | centre | s | draws | one mode minADE_1 | minADE_6 | minFDE_6 | brier-minFDE_6 | top-mode ECE (p, best) | OffRoadRate |")
print("|---|---|---|---|---|---|---|---|---|---|")
for split, title in (("calib", "calib (2 held-out towns)"), ("test", "Berlin (test)")):
    order = {"mean": 0, "median": 1, "draws": 2}
    runs = sorted((p for p in out.glob(f"{split}-*.json") if p.stem != f"{split}-cv"),
                  key=lambda p: (order[p.stem.split("-")[1]], json.loads(p.read_text())["draws"],
                                 json.loads(p.read_text())["latentScale"]))
    for p in runs:
        d = json.loads(p.read_text())
        t = d["topMode"]["6"]
        print(f"| {title} | {d['modeCentre']} | {d['latentScale']:g} | {d['draws']} | {d['minADE']['1']:.2f} | {d['minADE']['6']:.3f} | "
              f"{d['minFDE']['6']:.3f} | {d['brierMinFDE']['6']:.3f} | {t['ece']:.3f} ({t['probability']:.2f}, {t['best']:.2f}) | "
              f"{d['offRoadRate']:.3f} |")
PY
fitted=$(/usr/bin/python3 -c "import json; print(format(json.load(open('$out/test-median-fitted.json'))['latentScale'], 'g'))")
{
  echo
  /usr/bin/python3 scripts/spread_by_speed_report.py "$out" "$fitted"
  echo
  /usr/bin/python3 scripts/error_decomposition_report.py calib "$bench/calib" "$out/calib-mean-$fitted.jsonl" \
    "$out/calib-cv.jsonl" test "$bench/test" "$out/test-mean-$fitted.jsonl" "$out/test-cv.jsonl"
} >>"$out/report.md"
if [[ -n "${EVERY:-}" ]]; then
  [[ -d "$out/calib-every" ]] || "$mmst" data sumo --net "$bench/sumo/town-v1.net.xml" --fcd "$bench/sumo/town-v1.fcd.xml.gz" \
    --net "$bench/sumo/town-v2.net.xml" --fcd "$bench/sumo/town-v2.fcd.xml.gz" --stride-steps 10 --min-travel 0 \
    --out "$out/calib-every" >/dev/null
  "$mmst" calibrate --model "$model" --data "$out/calib-every" --out "$out/every-calibrated.mmst" --latent-scales "$fitted" \
    --threads "${THREADS:-2}" 2>/dev/null >"$out/every-calibrated.txt"
  every_t=$(sed -n 's/^mode_temperature \([0-9.]*\):.*/\1/p' "$out/every-calibrated.txt")
  for t in 0 "$every_t" 1.2; do
    for split in "$bench/test" "$EVERY"; do
      name=ece-$t-$( [[ "$split" == "$EVERY" ]] && echo every || echo moving )
      [[ -f "$out/$name.json" ]] || "$mmst" eval --model "$model" --data "$split" --k 1,6 --modes 200 --seed 7 \
        --onroad "${ONROAD:-4}" --max-samples 0 --generator-precision "${PRECISION:-fp32}" --threads "${THREADS:-2}" \
        --mode-temperature "$t" --json "$out/$name.json" >/dev/null 2>&1
    done
  done
  /usr/bin/python3 - "$out" "$every_t" >>"$out/report.md" <<'PY'
import json, sys
from pathlib import Path
out, every_t = Path(sys.argv[1]), sys.argv[2]
print(f"\nOne temperature for both Berlin splits, at the checkpoint's spread (T = {every_t}: fitted by `mmst calibrate` "
      "on every window of the calib towns):\n")
print("| T | windows that move: ECE (p, best) | every window: ECE (p, best) |")
print("|---|---|---|")
for p in sorted(out.glob("ece-*-moving.json"), key=lambda p: json.loads(p.read_text())["modeTemperature"]):
    cells = []
    for split in ("moving", "every"):
        d = json.loads((out / p.name.replace("moving", split)).read_text())
        t = d["topMode"]["6"]
        cells.append(f"{t['ece']:.3f} ({t['probability']:.2f}, {t['best']:.2f})")
    print(f"| {json.loads(p.read_text())['modeTemperature']:.2f} | {cells[0]} | {cells[1]} |")
PY
fi
cat "$out/report.md"
