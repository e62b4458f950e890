#!/usr/bin/env bash
# The `mmst` tool end to end: info, data (nuScenes fixture; SUMO when installed), viz, and clear
# non-zero exits on bad input. Usage: cli_test.sh MMST_BINARY TEST_DATA_DIR
source "$(dirname "$0")/test_lib.sh"
mmst=$1
data=$2

"$mmst" info --preset paper | grep -q '^parameters: 7483192 (29231 KiB as float32)$' || fail "paper preset count"
"$mmst" info --preset cpu --json | grep -q '"parameters"' || fail "info --json"
if "$mmst" info --preset nope 2>"$work/err"; then fail "unknown preset accepted"; fi
grep -q "unknown model preset 'nope'" "$work/err" || fail "unknown preset message"

# The shipped default model loads and is the cpu preset with the neighbours layer: the cpu
# preset's 1,013,512 parameters plus the layer's own higher capsules (7 x 7 x 4 primary capsules x
# 8 x 64 = 100,352), the final capsules' transforms of them (8 x 8 x 64 = 4,096) and the global
# base convolution's new channel (16 x 5 x 5 = 400).
"$mmst" info --model "$data/../../model/weights/mmst-cpu.mmst" >"$work/info" || fail "shipped model"
sum=$(sha256sum "$data/../../model/weights/mmst-cpu.mmst" | cut -d' ' -f1)
grep -q '^parameters: 1118360 ' "$work/info" && grep -q "^file: [0-9]* bytes, sha256 $sum\$" "$work/info" &&
  grep -q '"preset": "cpu"' "$work/info" && grep -q '"neighbors"' "$work/info" || fail "shipped model info"

root="$data/nuscenes_tiny"
"$mmst" data nuscenes --dataroot "$root" --version v1.0-tiny --split val --out "$work/nu" >"$work/out" 2>/dev/null
grep -q '^samples: 1$' "$work/out" || fail "nuscenes sample count: $(cat "$work/out")"
grep -q '"too_short":1' "$work/out" || fail "nuscenes refusal reasons"
"$mmst" viz --data "$work/nu" --index 0 --out "$work/nu.png" >/dev/null
[[ -s "$work/nu.png" ]] || fail "viz wrote nothing"
if "$mmst" viz --data "$work/nu" --index 5 --out "$work/x.png" 2>"$work/err"; then fail "index past the end accepted"; fi
grep -q "past the dataset's 1 samples" "$work/err" || fail "viz index message"
# A second build into the same directory is refused rather than mixed in.
if "$mmst" data nuscenes --dataroot "$root" --version v1.0-tiny --split all --out "$work/nu" 2>"$work/err" >/dev/null; then
  fail "overwrote a dataset"
fi
grep -q "already holds a dataset" "$work/err" || fail "overwrite message"
if "$mmst" data nuscenes --dataroot "$root" --version v1.0-nope --split all --out "$work/nu2" 2>"$work/err" >/dev/null; then
  fail "missing tables accepted"
fi
grep -q "log.json" "$work/err" || fail "missing table message"

if command -v netgenerate >/dev/null && command -v sumo >/dev/null && [[ -f /usr/share/sumo/tools/randomTrips.py ]]; then
  export SUMO_HOME=${SUMO_HOME:-/usr/share/sumo}
  netgenerate --grid --grid.number 3 --grid.length 100 --sidewalks.guess --crossings.guess --seed 2 \
    -o "$work/g.net.xml" >/dev/null 2>&1
  /usr/bin/python3 /usr/share/sumo/tools/randomTrips.py -n "$work/g.net.xml" -o "$work/t.xml" -e 60 -p 2 --seed 2 >/dev/null 2>&1
  sumo -n "$work/g.net.xml" -r "$work/t.xml" --step-length 0.5 --end 90 --seed 2 --fcd-output "$work/f.xml" \
    --ignore-route-errors --no-step-log --no-warnings >/dev/null 2>&1
  "$mmst" data sumo --net "$work/g.net.xml" --fcd "$work/f.xml" --out "$work/sumo" >"$work/out" 2>/dev/null
  n=$(sed -n 's/^samples: //p' "$work/out")
  [[ "$n" -gt 0 ]] || fail "no SUMO samples"
  "$mmst" viz --data "$work/sumo" --index $((n - 1)) --out "$work/sumo.png" >/dev/null
  # train -> eval -> viz through the real tools, then resume to a second epoch.
  "$mmst" train --data "$work/sumo" --val "$work/sumo" --preset cpu --out "$work/m.mmst" --epochs 1 --max-steps 2 \
    --batch 8 --n 4 --threads 1 >/dev/null 2>&1 || fail "train"
  [[ -s "$work/m.mmst" && -s "$work/m.mmst.state" ]] || fail "train wrote no checkpoint"
  "$mmst" train --data "$work/sumo" --preset cpu --out "$work/m.mmst" --epochs 2 --max-steps 2 --batch 8 --n 4 \
    --threads 1 --resume >/dev/null 2>&1 || fail "resume"
  [[ $(wc -l <"$work/m.mmst.log.jsonl") -eq 2 ]] || fail "resumed log should have 2 epochs"
  # The same as a data-parallel group of two ranks on this machine (scripts/train-group.sh).
  "$(dirname "$0")/../scripts/train-group.sh" 2 -- "$mmst" train --data "$work/sumo" --preset cpu \
    --out "$work/g.mmst" --epochs 1 --max-steps 2 --batch 4 --n 4 --threads 1 >"$work/group.out" 2>&1 \
    || fail "train-group: $(cat "$work/group.out" "$work"/g.mmst.rank*.log)"
  [[ -s "$work/g.mmst" && $(wc -l <"$work/g.mmst.log.jsonl") -eq 1 ]] || fail "the group wrote no checkpoint"
  grep -q "rank 0 of 2" "$work/g.mmst.rank0.log" || fail "rank 0 did not say its group: $(cat "$work/g.mmst.rank0.log")"
  "$mmst" info --model "$work/m.mmst" | grep -q '^parameters: ' || fail "info --model"
  "$mmst" eval --model "$work/m.mmst" --data "$work/sumo" --k 1,5 --max-samples 20 --json "$work/e.json" >/dev/null 2>&1 \
    || fail "eval"
  grep -q '"minADE"' "$work/e.json" && grep -q '"samples": 20' "$work/e.json" || fail "eval json: $(cat "$work/e.json")"
  "$mmst" eval --baseline cv --data "$work/sumo" --k 1,5 --max-samples 20 --json "$work/cv.json" >/dev/null 2>&1 || fail "eval cv"
  grep -q '"5": null' "$work/cv.json" || fail "cv has one mode: k=5 must be null"
  "$mmst" viz --data "$work/sumo" --index 0 --model "$work/m.mmst" --k 5 --baseline cv --out "$work/m.png" >/dev/null \
    || fail "viz --model"
  # The neighbours layer: the SUMO dataset keeps its run's vehicles; grow the model by the layer,
  # train it a step, evaluate it with modes (brier-minFDE, the top mode's calibration, per window).
  grep -q '"scenes"' "$work/sumo/dataset.json" && ls "$work/sumo/scenes/"*.tracks >/dev/null || fail "no scene tracks"
  "$mmst" train --data "$work/sumo" --init-from "$work/m.mmst" --neighbors --out "$work/nb.mmst" --epochs 1 --max-steps 2 \
    --batch 8 --n 4 --threads 1 >/dev/null 2>"$work/nb.err" || fail "train --neighbors: $(cat "$work/nb.err")"
  grep -q "grown by the neighbours layer" "$work/nb.err" || fail "--neighbors did not grow the model"
  "$mmst" info --model "$work/nb.mmst" | grep -q 'neighbors' || fail "info: no neighbors layer"
  "$mmst" eval --model "$work/nb.mmst" --data "$work/sumo" --k 1,6 --modes 30 --max-samples 20 --json "$work/nb.json" \
    --per-window "$work/nb.jsonl" >/dev/null 2>&1 || fail "eval --neighbors model"
  grep -q '"brierMinFDE"' "$work/nb.json" && grep -q '"ece"' "$work/nb.json" || fail "eval: no brier-minFDE / ECE"
  [[ $(wc -l <"$work/nb.jsonl") -eq 20 ]] && grep -q '"leader_m"' "$work/nb.jsonl" || fail "eval --per-window"
  # Each window's best final point split along / across the truth's travel: its length is the window's minFDE_k.
  /usr/bin/python3 -c 'import json, math, sys
for line in open(sys.argv[1]):
    w = json.loads(line)
    for k, e in w["finalError"].items():
        assert abs(math.hypot(e["along"], e["across"]) - w["minFDE"][k]) < 1e-6, (k, e, w["minFDE"])' "$work/nb.jsonl" \
    || fail "eval --per-window: finalError is not the best final point's error"
  "$mmst" viz --data "$work/sumo" --index $((n / 2)) --model "$work/nb.mmst" --k 5 --out "$work/nb.png" >/dev/null \
    || fail "viz --model (neighbours)"
  "$mmst" eval --model "$work/nb.mmst" --data "$work/sumo" --k 1,5 --max-samples 5 --no-neighbors >/dev/null 2>&1 \
    || fail "eval --no-neighbors"
  # Calibrating the modes' probabilities: the fitted temperature travels in the checkpoint.
  "$mmst" calibrate --model "$work/nb.mmst" --data "$work/sumo" --out "$work/cal.mmst" --k 3 --draws 30 \
    --max-samples 20 --onroad 1 --mode-seeding density --mode-density-radius 7 --mode-distance rising \
    >"$work/cal.out" 2>/dev/null || fail "calibrate"
  t=$(sed -n 's/^mode_temperature \([0-9.]*\):.*/\1/p' "$work/cal.out")
  [[ -n "$t" ]] || fail "calibrate printed no temperature: $(cat "$work/cal.out")"
  "$mmst" eval --model "$work/cal.mmst" --data "$work/sumo" --k 1,3 --modes 30 --max-samples 5 --json "$work/cal.json" \
    >/dev/null 2>&1 || fail "eval of the calibrated model"
  /usr/bin/python3 -c "import json,sys; j=json.load(open('$work/cal.json')); sys.exit(abs(j['modeTemperature'] - $t) > 1e-9)" \
    || fail "eval did not use the checkpoint's temperature $t"
  # ... and so does the spread of the modes' draws (fitted first); samples are drawn from the prior.
  s=$(sed -n 's/^mode_latent_scale \([0-9.]*\):.*/\1/p' "$work/cal.out")
  [[ -n "$s" ]] || fail "calibrate printed no latent scale: $(cat "$work/cal.out")"
  /usr/bin/python3 -c "import json,sys; j=json.load(open('$work/cal.json')); sys.exit(abs(j['latentScale'] - $s) > 1e-9)" \
    || fail "eval's modes were not drawn at the checkpoint's spread $s"
  # ... and the clustering they were fitted at (seeding, distance), unless the command line names another.
  /usr/bin/python3 -c "import json,sys; j=json.load(open('$work/cal.json'))
sys.exit(j['modeSeeding'] != 'density' or j['modeDensityRadius'] != 7 or j['modeDistance'] != 'rising')" \
    || fail "eval did not cluster the modes as the checkpoint was calibrated (density, 7 m, rising)"
  "$mmst" eval --model "$work/cal.mmst" --data "$work/sumo" --k 1,3 --modes 30 --max-samples 5 --mode-seeding kmeans++ \
    --mode-distance final --json "$work/cal-kpp.json" >/dev/null 2>&1 || fail "eval --mode-seeding kmeans++"
  /usr/bin/python3 -c "import json,sys; j=json.load(open('$work/cal-kpp.json'))
sys.exit(j['modeSeeding'] != 'kmeans++' or j['modeDistance'] != 'final')" \
    || fail "--mode-seeding / --mode-distance did not override the checkpoint's"
  "$mmst" eval --model "$work/cal.mmst" --data "$work/sumo" --k 1,3 --max-samples 5 --json "$work/cal-samples.json" \
    >/dev/null 2>&1 || fail "samples eval of the calibrated model"
  /usr/bin/python3 -c "import json,sys; sys.exit(json.load(open('$work/cal-samples.json'))['latentScale'] != 1)" \
    || fail "eval's samples were not drawn from the prior"
  # The temperature fitted on another split (--temperature-data, at the spread chosen on --data) is that
  # split's own: the same fit (T, NLL and ECE) as calibrating on it alone at that spread, not --data's.
  "$mmst" data sumo --net "$work/g.net.xml" --fcd "$work/f.xml" --stride-steps 3 --min-travel 0 --out "$work/sumo-all" \
    >/dev/null 2>&1 || fail "data sumo --min-travel 0"
  calibrate_t() {  # calibrate_t OUT ARG...: `mmst calibrate`'s temperature line with ARG... (one spread, 1.2)
    "$mmst" calibrate --model "$work/nb.mmst" --out "$work/$1.mmst" --k 3 --draws 30 --max-samples 20 --onroad 1 \
      --latent-scales 1.2 "${@:2}" >"$work/$1.out" 2>/dev/null || fail "calibrate ${*:2}"
    grep '^mode_temperature ' "$work/$1.out"
  }
  t_split=$(calibrate_t cal-t --data "$work/sumo" --temperature-data "$work/sumo-all")
  t_all=$(calibrate_t cal-all --data "$work/sumo-all")
  t_data=$(calibrate_t cal-data --data "$work/sumo")
  [[ -n "$t_split" && "$t_split" == "$t_all" ]] || fail "--temperature-data fitted '$t_split', the split alone '$t_all'"
  [[ "${t_split%% on *}" != "${t_data%% on *}" ]] || fail "--temperature-data fitted what --data alone does: '$t_data'"
  if "$mmst" calibrate --model "$work/nb.mmst" --data "$work/sumo" --temperature-data "$work/nope" --out "$work/x.mmst" \
    2>"$work/err" >/dev/null; then fail "a missing --temperature-data accepted"; fi
  grep -q -- "--temperature-data" "$work/err" || fail "missing --temperature-data message: $(cat "$work/err")"
  # The learned baselines through the same tools: train, eval (k above the modes: null), viz --modes.
  "$mmst" train --kind covernet --epsilon 4 --backbone-width 4 --hidden 16 --data "$work/sumo" --preset cpu \
    --out "$work/cn.mmst" --epochs 1 --max-steps 2 --batch 8 --optimizer adam --threads 1 >/dev/null 2>"$work/cn.err" \
    || fail "train covernet: $(cat "$work/cn.err")"
  grep -q "CoverNet trajectory set at eps 4 m:" "$work/cn.err" || fail "no trajectory-set message"
  "$mmst" eval --model "$work/cn.mmst" --data "$work/sumo" --k 1,100000 --max-samples 10 --json "$work/cn.json" \
    >/dev/null 2>&1 && fail "k above the sampler limit accepted"
  "$mmst" eval --model "$work/cn.mmst" --data "$work/sumo" --k 1,5000 --max-samples 10 --json "$work/cn.json" >/dev/null 2>&1 \
    || fail "eval covernet"
  grep -q '"model": "CoverNet (eps 4 m' "$work/cn.json" && grep -q '"5000": null' "$work/cn.json" || fail "covernet eval: $(cat "$work/cn.json")"
  "$mmst" viz --data "$work/sumo" --index 0 --model "$work/m.mmst" --modes "$work/cn.mmst" --k 5 --out "$work/cn.png" \
    >/dev/null || fail "viz --modes"
  printf 'garbage' >"$work/bad.mmst"
  if "$mmst" eval --model "$work/bad.mmst" --data "$work/sumo" 2>"$work/err" >/dev/null; then fail "corrupt model accepted"; fi
  grep -q "bad.mmst" "$work/err" || fail "corrupt model message"
  echo '<net><edge id="e"><lane id="e_0" shape="0,0 x,1"/></edge></net>' >"$work/bad.net.xml"
  if "$mmst" data sumo --net "$work/bad.net.xml" --fcd "$work/f.xml" --out "$work/bad" 2>"$work/err" >/dev/null; then
    fail "malformed net accepted"
  fi
  grep -q 'bad.net.xml: <lane id="e_0">' "$work/err" || fail "malformed net message: $(cat "$work/err")"
fi
echo "cli_test: all checks passed"
