#!/usr/bin/env bash
# Where k-means starts (docs/DIAGNOSIS.md, "Where the modes start"): MODEL's six modes of 200 draws,
# as served (on-road preference ONROAD, seed 7, the checkpoint's spread and temperature), seeded by
# k-means++ (as served) or by density (`mmst eval --mode-seeding density`: greedy non-maximum
# suppression on the draws' final points at each radius of RADII), with the seeds kept as the
# centres (0 Lloyd iterations) or k-means run from them (50); on the calib towns
# built with turnarounds (where the checkpoint was calibrated, so where a choice may be made) and on
# the Berlin test split, with each density variant's paired per-window minFDE_6 difference from
# k-means++. Then what k-means measures (docs/DIAGNOSIS.md, "What the modes' k-means measures"):
# the checkpoint's own clustering with each distance of DISTANCES (`mmst eval --mode-distance`),
# paired against the checkpoint's own (every point alike).
# Usage: scripts/modes-seeding-experiment.sh BENCH_DIR CALIB_DIR OUT_DIR [MODEL]   (default model/weights/mmst-cpu.mmst)
#   CALIB_DIR: the calib split to choose on (priority-junctions-experiment.sh's calib-turnarounds/data).
#   Env: RADII ("2 4 6 8 10 15 20"), ITERATIONS ("0 50"), DISTANCES ("rising final"; " " for none), ONROAD (4), PRECISION (fp32), THREADS (2), MMST (build/bin/mmst).
# Writes OUT_DIR/{calib,test}-*.json(l) and OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: modes-seeding-experiment.sh BENCH_DIR CALIB_DIR OUT_DIR [MODEL]"
bench=${1:?$usage} calib=${2:?$usage} out=${3:?$usage}
model=${4:-model/weights/mmst-cpu.mmst}
mmst=${MMST:-build/bin/mmst}
mkdir -p "$out"
run() {  # run SPLIT DATA NAME ARGS...: six modes as served, each window's line, once
  local split=$1 data=$2 name=$3; shift 3
  [[ -f "$out/$split-$name.json" && "$out/$split-$name.json" -nt "$model" ]] && return
  "$mmst" eval --model "$model" --data "$data" --k 1,6 --modes 200 --seed 7 --onroad "${ONROAD:-4}" --max-samples 0 \
    --generator-precision "${PRECISION:-fp32}" --threads "${THREADS:-2}" --json "$out/$split-$name.json" \
    --per-window "$out/$split-$name.jsonl" "$@" >/dev/null 2>&1
}
for split in calib:"$calib" test:"$bench/test"; do
  run "${split%%:*}" "${split#*:}" kmeans --mode-seeding kmeans++ --mode-distance trajectory
  for r in ${RADII:-2 4 6 8 10 15 20}; do
    for it in ${ITERATIONS:-0 50}; do
      run "${split%%:*}" "${split#*:}" "density-$r-$it" --mode-seeding density --mode-density-radius "$r" \
        --mode-iterations "$it" --mode-distance trajectory
    done
  done
  [[ -n "${DISTANCES+x}" && -z "${DISTANCES// /}" ]] && continue
  run "${split%%:*}" "${split#*:}" served --mode-distance trajectory
  for d in ${DISTANCES:-rising final}; do run "${split%%:*}" "${split#*:}" "distance-$d" --mode-distance "$d"; done
done
machine="$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)"
/usr/bin/python3 - "$out" "$model" "$machine" >"$out/report.md" <<'PY'
import json, sys
from pathlib import Path
sys.path.insert(0, "scripts")
from report_lib import paired_difference
out, model, machine = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
first = json.loads((out / "calib-kmeans.json").read_text())
print(f"Model `{model}`, six modes of 200 draws as served (on-road preference {first['onroadCandidates']}, seed 7, "
      f"{first['generatorPrecision']} generator, s = {first['latentScale']:g}, T = {first['modeTemperature']:.2f}); "
      f"paired: the mean per-window minFDE_6 difference from k-means++, with its standard error; machine: {machine}.\n")
print("| split | seeding | radius (m) | Lloyd iterations | minADE_6 | minFDE_6 | paired minFDE_6 | brier-minFDE_6 | "
      "top-mode ECE (p, best) | OffRoadRate |")
print("|---|---|---|---|---|---|---|---|---|---|")
def key(p):
    d = json.loads(p.read_text())
    return (d["modeSeeding"] != "kmeans++", d.get("modeDensityRadius", 0), d["modeIterations"])
splits = (("calib", "calib towns with turnarounds"), ("test", "Berlin (test)"))
for split, title in splits:
    for p in sorted([*out.glob(f"{split}-kmeans.json"), *out.glob(f"{split}-density-*.json")], key=key):
        d = json.loads(p.read_text())
        t = d["topMode"]["6"]
        if d["modeSeeding"] == "kmeans++":
            radius, paired = "-", "-"
        else:
            radius = f"{d['modeDensityRadius']:g}"
            paired = "%+.3f +- %.3f" % paired_difference(out / f"{split}-kmeans.jsonl", p.with_suffix(".jsonl"))
        print(f"| {title} | {d['modeSeeding']} | {radius} | {d['modeIterations']} | {d['minADE']['6']:.3f} | "
              f"{d['minFDE']['6']:.3f} | {paired} | {d['brierMinFDE']['6']:.3f} | {t['ece']:.3f} "
              f"({t['probability']:.2f}, {t['best']:.2f}) | {d['offRoadRate']:.3f} |")
if any(out.glob("calib-served.json")):
    print("\nWhat k-means measures, at the checkpoint's seeding; paired against every point alike (trajectory).\n")
    print("| split | distance | minADE_6 | minFDE_6 | paired minFDE_6 | paired minADE_6 | brier-minFDE_6 | "
          "top-mode ECE (p, best) | OffRoadRate |")
    print("|---|---|---|---|---|---|---|---|---|")
    for split, title in splits:
        for p in [out / f"{split}-served.json", *sorted(out.glob(f"{split}-distance-*.json"))]:
            if not p.exists():
                continue
            d = json.loads(p.read_text())
            t = d["topMode"]["6"]
            paired_fde = paired_ade = "-"
            if not p.stem.endswith("-served"):
                base = out / f"{split}-served.jsonl"
                paired_fde = "%+.3f +- %.3f" % paired_difference(base, p.with_suffix(".jsonl"))
                paired_ade = "%+.3f +- %.3f" % paired_difference(base, p.with_suffix(".jsonl"), metric="minADE")
            print(f"| {title} | {d['modeDistance']} | {d['minADE']['6']:.3f} | {d['minFDE']['6']:.3f} | {paired_fde} | "
                  f"{paired_ade} | {d['brierMinFDE']['6']:.3f} | {t['ece']:.3f} ({t['probability']:.2f}, "
                  f"{t['best']:.2f}) | {d['offRoadRate']:.3f} |")
PY
cat "$out/report.md"
