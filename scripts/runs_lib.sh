# shellcheck shell=bash disable=SC2154,SC2034  # flags, order and jobs come from the caller; the split titles go to it
# Sourced by the experiment scripts. run_named (scripts/diagnose.sh, scripts/budget-compare.sh:
# named runs side by side) needs from its caller an associative array `flags` (the known names), an
# array `order` (them, in order, for the error), `jobs` (runs at a time) and a function `run NAME`;
# mixed_train_args serves the scripts that train on the mixed data, served_score those that score arms as served,
# dataset_args and dataset_again those that build a dataset from another's inputs, town_splits those that add procedural towns
# to one; train_calibrated, copy_arm, copy_base_scores, score_held_out, score_split and held_out_report those that train
# arms on from a shipped model (or reuse another experiment's), score and report them.
run_named() {  # run_named WHAT NAME...: `run NAME` for each, `jobs` at a time; an unknown NAME ends the script
  local what=$1 i=0 name
  shift
  for name in "$@"; do
    [[ -n "${flags[$name]+x}" ]] || { echo "$(basename "$0" .sh): unknown $what '$name' (known: ${order[*]})" >&2; exit 2; }
    run "$name" &
    if ((++i % jobs == 0)); then wait; fi
  done
  wait
}
served_score() {  # served_score MMST THREADS PREFIX MODEL DATA: PREFIX-samples.json (k 1, 5, 10) and
  # PREFIX-modes.json(l) (six modes of 200 draws, each window's line), as served (on-road preference 4),
  # seed 7, fp32 generator, each once
  [[ -f "$3-samples.json" ]] || "$1" eval --data "$5" --seed 7 --max-samples 0 --threads "$2" --model "$4" \
    --k 1,5,10 --onroad 4 --generator-precision fp32 --json "$3-samples.json" >/dev/null 2>&1
  [[ -f "$3-modes.json" ]] || "$1" eval --data "$5" --seed 7 --max-samples 0 --threads "$2" --model "$4" \
    --k 1,6 --modes 200 --onroad 4 --generator-precision fp32 --json "$3-modes.json" --per-window "$3-modes.jsonl" \
    >/dev/null 2>&1
}
train_calibrated() {  # train_calibrated MMST THREADS OUT ARM DATA BASE VAL CALIB [FLAGS...]: OUT/ARM.mmst trained
  # from BASE's weights on DATA (a fresh Adam, a half cosine from LR, the ELBO and off-road 2 terms, FLAGS,
  # EPOCHS x STEPS, SEED; resumed from its last epoch when rerun), then OUT/ARM-ct.mmst calibrated on CALIB, once
  local mmst=$1 threads=$2 out=$3 arm=$4 data=$5 base=$6 val=$7 calib=$8
  shift 8
  # A run whose log holds every epoch is done (resuming it would load its data to train nothing).
  [[ -f "$out/$arm.mmst.log.jsonl" && $(wc -l <"$out/$arm.mmst.log.jsonl") -ge ${EPOCHS:-5} ]] ||
    "$mmst" train --data "$data" --val "$val" --init-from "$base" --optimizer adam \
      --lr "${LR:-1.5e-4}" --lr-schedule cosine --elbo-weight 1 --offroad-weight 2 "$@" --epochs "${EPOCHS:-5}" \
      --max-steps "${STEPS:-2000}" --seed "${SEED:-9}" --threads "$threads" --loader-threads 1 --resume \
      --out "$out/$arm.mmst" >"$out/$arm.train.txt" 2>"$out/$arm.train.err"
  calibrate_once "$mmst" "$threads" "$out" "$arm-ct" "$out/$arm.mmst" "$calib"
}
copy_arm() {  # copy_arm FROM OUT ARM: another experiment's trained and calibrated ARM (FROM/ARM.mmst, its log,
  # FROM/ARM-ct.mmst) and its scores (FROM/scores/*-ARM-*) into OUT, so that train_calibrated and score_split
  # find them done; each file once
  local from=$1 out=$2 arm=$3 f dest
  for f in "$from/$arm".mmst "$from/$arm".mmst.log.jsonl "$from/$arm"-ct.{mmst,calibrated} "$from"/scores/*-"$arm"-*; do
    [[ -e "$f" ]] || { echo "$(basename "$0" .sh): $f is missing" >&2; exit 2; }
    [[ "$f" == */scores/* ]] && dest=$out/scores || dest=$out
    [[ -e "$dest/$(basename "$f")" ]] || cp "$f" "$dest/"
  done
}
copy_base_scores() {  # copy_base_scores FROM OUT: FROM's scores of its base and of constant velocity into OUT/scores, once
  local f
  for f in "$1"/scores/*-base-* "$1"/scores/*-cv.json*; do
    [[ -e "$2/scores/$(basename "$f")" ]] || cp "$f" "$2/scores/"
  done
}
dataset_args() {  # dataset_args DATASET_DIR: the `mmst data sumo` words that built it, one a line: each input's
  # --net NET --fcd FCD, then its window's --stride-steps and --min-travel (read back from its dataset.json)
  /usr/bin/python3 - "$1" <<'PY'
import json, sys
d = json.load(open(sys.argv[1] + "/dataset.json"))
for i in d["inputs"]:
    print("--net", i["net"], "--fcd", i["fcd"], sep="\n")
w = d["window"]
print("--stride-steps", w["stride_steps"], "--min-travel", w["min_travel_m"], sep="\n")
PY
}
dataset_again() {  # dataset_again MMST DATASET_DIR OUT MIN_TRAVEL [ARG...]: OUT from DATASET_DIR's own inputs and window
  # (dataset_args) with --min-travel MIN_TRAVEL instead (0: no window refused for standing) and ARG... (more --net /
  # --fcd pairs), once
  [[ -f "$3/dataset.json" ]] && return
  local words
  mapfile -t words < <(dataset_args "$2")
  words[-1]=$4  # the last word is --min-travel's value
  "$1" data sumo "${words[@]}" "${@:5}" --out "$3" >"$3.txt"
}
town_splits() {  # town_splits MMST PREFIX DATASET_DIR: where they are not yet simulated, the caller's `towns` (sumo_lib.sh
  # towns, into $out/sumo: PREFIX-1, -2 and -3 to train on, PREFIX-v held out), the three simulated with each of
  # town_seeds and PREFIX-v once (as the other held-out splits); then, once each, $out/PREFIX-train (DATASET_DIR's own
  # inputs and window, and the three towns' simulations) and $out/PREFIX-val (PREFIX-v, built as a held-out split is)
  local mmst=$1 p=$2 args
  if [[ ! -f "$out/sumo/$p-v.fcd.xml.gz" || ! -f "$out/sumo/$p-3-${town_seeds##* }.fcd.xml.gz" ]]; then
    towns
    simulate_seeds "$p-1" "$p-2" "$p-3"
    simulate "$p-v" "$out/sumo/$p-v.net.xml" 201 1.5 600
  fi
  if [[ ! -f "$out/$p-train/dataset.json" ]]; then
    mapfile -t args < <(dataset_args "$3")
    # shellcheck disable=SC2046  # seeds_pairs' words
    "$mmst" data sumo "${args[@]}" $(seeds_pairs "$p-1" "$p-2" "$p-3") --out "$out/$p-train" >"$out/$p-train.txt"
  fi
  # shellcheck disable=SC2046  # pairs' words
  [[ -f "$out/$p-val/dataset.json" ]] ||
    "$mmst" data sumo $(pairs "$p-v") --stride-steps 10 --min-travel 0.5 --out "$out/$p-val" >"$out/$p-val.txt"
}
calibrate_once() {  # calibrate_once MMST THREADS OUT NAME MODEL DATA [FLAGS...]: OUT/NAME.mmst, MODEL with its modes
  # fitted on DATA (and FLAGS: `mmst calibrate`'s; OUT/NAME.calibrate.txt its report), once
  [[ -f "$3/$4.calibrated" ]] || { "$1" calibrate --model "$5" --data "$6" --out "$3/$4.mmst" --threads "$2" "${@:7}" \
    >"$3/$4.calibrate.txt" && touch "$3/$4.calibrated"; }
}
score_split() {  # score_split MMST THREADS OUT KEY DATA BASE ARM...: BASE (as OUT/scores/KEY-base) and each
  # OUT/ARM-ct.mmst (KEY-ARM) scored as served (served_score) on the split DATA, with constant velocity on it (KEY-cv)
  local mmst=$1 threads=$2 out=$3 key=$4 data=$5 base=$6 arm
  shift 6
  served_score "$mmst" "$threads" "$out/scores/$key-base" "$base" "$data"
  for arm in "$@"; do served_score "$mmst" "$threads" "$out/scores/$key-$arm" "$out/$arm-ct.mmst" "$data"; done
  [[ -f "$out/scores/$key-cv.json" ]] || "$mmst" eval --data "$data" --baseline cv --k 1 --max-samples 0 \
    --json "$out/scores/$key-cv.json" --per-window "$out/scores/$key-cv.jsonl" >/dev/null 2>&1
}
score_held_out() {  # score_held_out MMST THREADS OUT BENCH PRIO BASE ARM...: score_split on the calib towns (calib),
  # their build with turnarounds (ctval), the held-out priority town with turnarounds (uval) and Berlin (test)
  local mmst=$1 threads=$2 out=$3 bench=$4 prio=$5 base=$6 split
  shift 6
  for split in calib:"$bench/calib" ctval:"$prio/calib-turnarounds/data" uval:"$prio/turnarounds-val" test:"$bench/test"; do
    score_split "$mmst" "$threads" "$out" "${split%%:*}" "${split#*:}" "$base" "$@"
  done
}
# The titles of score_held_out's splits, and of the held-out close-junction town's (close), for arms_report.
held_out_splits=(--split "calib=calib (2 held-out towns)" --split "ctval=calib towns built with turnarounds"
  --split "uval=held-out priority town, turnarounds")
close_split=(--split "close=held-out close-junction town")
berlin_split=(--split "test=Berlin (test)")
held_out_report() {  # held_out_report OUT INTRO ARG...: OUT/report.md (and stdout) from arms_report.py over OUT/scores,
  # paired against base, on this machine; ARG...: the splits in the table's order, any --pair, then the arms
  local out=$1 intro=$2
  shift 2
  /usr/bin/python3 scripts/arms_report.py --scores "$out/scores" --reference base --intro "$intro" \
    --machine "$(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(date -u +%Y-%m-%d)" "$@" >"$out/report.md"
  cat "$out/report.md"
}
cv_reference() {  # cv_reference MMST TEST_DIR OUT_DIR EVAL_N: constant velocity on the test split, once
  [[ -f "$3/cv.eval.json" ]] || "$1" eval --baseline cv --data "$2" --k 1 --max-samples "$4" \
    --json "$3/cv.eval.json" >/dev/null 2>&1
}
mixed_train_args() {  # mixed_train_args BENCH_DIR DENSE_DIR [FREE_DIR]: sets `args` to the --net/--fcd pairs of the mixed
  # training data (scripts/train-mixed.sh): the benchmark's training networks, as its train split
  # records them (never validation's, calib's or Berlin), in the folder's order, then the dense
  # simulations of scripts/dense-traffic-experiment.sh on the same networks (DENSE_DIR/bench/sumo's
  # own copy of a network where it ran with NET_DIR). FREE_DIR: the free traffic's networks and
  # simulations from FREE_DIR/sumo instead of the benchmark's (the same names).
  local bench=$1 dense=$2 free=${3:-$1} train_nets fcd name net
  args=()
  train_nets=" $(/usr/bin/python3 -c 'import json, os, sys
print(" ".join(os.path.basename(i["net"])[:-len(".net.xml")] for i in json.load(open(sys.argv[1]))["inputs"]))' \
    "$bench/train/dataset.json") "
  for fcd in "$free"/sumo/*.fcd.xml.gz; do
    name=$(basename "$fcd" .fcd.xml.gz)
    [[ "$train_nets" == *" $name "* ]] || continue
    args+=(--net "$free/sumo/$name.net.xml" --fcd "$fcd")
  done
  for fcd in "$dense"/bench/sumo/*.fcd.xml.gz; do
    name=$(basename "$fcd" .fcd.xml.gz) net=$bench/sumo/$name.net.xml
    [[ -f "$dense/bench/sumo/$name.net.xml" ]] && net=$dense/bench/sumo/$name.net.xml
    args+=(--net "$net" --fcd "$fcd")
  done
}
