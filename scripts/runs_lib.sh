# Sourced by the experiment scripts that train named runs side by side (scripts/diagnose.sh,
# scripts/budget-compare.sh). Needs from its caller: an associative array `flags` (the known
# names), an array `order` (them, in order, for the error), `jobs` (runs at a time) and a function
# `run NAME`.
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
cv_reference() {  # cv_reference MMST TEST_DIR OUT_DIR EVAL_N: constant velocity on the test split, once
  [[ -f "$3/cv.eval.json" ]] || "$1" eval --baseline cv --data "$2" --k 1 --max-samples "$4" \
    --json "$3/cv.eval.json" >/dev/null 2>&1
}
