#!/usr/bin/env bash
# ardop-pick-place end to end in lock-step simulation (--sim --fast: it starts
# ardop-sim, ardop-controller, ardop-motion and ardop-vision itself on an
# isolated bus): one trial at a random placement (seed 7, not hand-tuned) must
# succeed, with its report lines; a placement out of reach must end with a
# clear message and exit status 3 before anything starts or moves.
# The errors are checked against 1 cm here (the paper's e_z bound; the goal of
# 0.5 cm is measured over many trials in docs/experiments.md).
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
config=$source_dir/config/ardop.yaml
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
pick_place=("$source_dir/tools/netns-run" "$build/bin/ardop-pick-place" --config "$config")

# 1. Out of reach: refused at once, nothing started.
set +e
"${pick_place[@]}" --sim --fast --ball 0.62,0.40 >"$tmp/far.out" 2>"$tmp/far.err"
code=$?
set -e
[ $code -eq 3 ] || fail "out of reach: exit $code (want 3)"
grep -q "out of reach, nothing moved: ball out of reach of the left arm" "$tmp/far.out" ||
  fail "out of reach: no clear message: $(cat "$tmp/far.out")"
grep -q "simulated stack" "$tmp/far.err" && fail "out of reach: the stack was started"
echo "ok: out of reach refused: $(tail -1 "$tmp/far.out")"

# 2. One random placement, perceived by ardop-vision, executed.
set +e
"${pick_place[@]}" --sim --fast --trials 1 --seed 7 --camera-rate 2 --run-dir "$tmp/run" \
  >"$tmp/trial.out" 2>"$tmp/trial.err"
code=$?
set -e
cat "$tmp/trial.out"
[ $code -eq 0 ] || fail "random trial: exit $code; stderr ends: $(tail -5 "$tmp/trial.err")"
grep -q "^trial 1: vision: ball at" "$tmp/trial.out" || fail "random trial: no vision line"
# No move ends with an arm truly away from the controller's estimate.
if grep -q "the arm stalled" "$tmp/trial.err"; then
  fail "random trial: $(grep -m1 "the arm stalled" "$tmp/trial.err")"
fi
last=$(tail -1 "$tmp/trial.out")
re='^pick-place: 1/1 succeeded, max error e_x=([0-9.]+) e_y=([0-9.]+) e_z=([0-9.]+) cm$'
if [[ $last =~ $re ]]; then
  for e in "${BASH_REMATCH[@]:1}"; do
    awk -v e="$e" 'BEGIN { exit !(e < 1.0) }' || fail "random trial: error $e cm >= 1 cm"
  done
else
  fail "random trial: last line '$last'"
fi
((failures == 0)) || { echo "$failures failure(s)"; exit 1; }
echo "pick-place in simulation: ok"
