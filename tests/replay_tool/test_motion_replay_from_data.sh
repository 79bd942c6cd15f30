#!/usr/bin/env bash
# ardop-replay on ardop-motion, from the log in tests/data/ (regenerate it
# with tests/data/record_motion_session.sh), on an isolated bus: a fresh
# ardop-motion answers every recorded IK request with the recorded solutions
# and every plan request with the recorded trajectory; a changed robot (L2 one
# millimetre longer) fails with the channel, log time and field of the first
# difference; a missing process and a motion command as input are refused.
#
# Tolerances: utime and the solvers' own timings (solve_time_s,
# planning_time_s) are wall-clock and ignored; every other real number within
# 1e-9 (rad, s), integers, strings and lengths exactly. The planner's random
# numbers are seeded once per process (PlannerParams::random_seed), so a fresh
# ardop-motion answering the same requests in the same order plans the same
# paths.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
log=$source_dir/tests/data/motion_session.lcm
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ -s "$log" ] || { echo "FAIL: no $log (tests/data/record_motion_session.sh makes it)"; exit 1; }

"$source_dir/tools/netns-run" bash -c '
  set -u
  build=$1 tmp=$2 log=$3 source_dir=$4
  fail() { echo "FAIL: $*"; cat "$tmp/replay.out"; exit 1; }
  replay() {
    "$build/bin/ardop-replay" "$log" --inputs ARDOP_JOINT_STATE,ARDOP_OCTOMAP,ARDOP_IK_REQUEST,ARDOP_PLAN_REQUEST \
      --outputs ARDOP_IK_RESPONSE,ARDOP_PLAN_RESPONSE \
      --tolerance utime=ignore,solve_time_s=ignore,planning_time_s=ignore --default-tolerance 1e-9 \
      "$@" >"$tmp/replay.out" 2>"$tmp/replay.err"
  }
  start_motion() {
    "$build/bin/ardop-motion" "$@" 2>"$tmp/motion.log" & motion=$!
    "$build/tests/bus_probe" heartbeat ardop-motion --timeout 30 >/dev/null 2>&1 || fail "no ardop-motion"
  }

  start_motion
  replay; code=$?
  kill -TERM $motion; wait $motion
  [ $code -eq 0 ] || fail "the recorded session does not replay: exit $code"
  grep -q "^ARDOP_IK_RESPONSE: 10 recorded, 10 replayed, 0 differ$" "$tmp/replay.out" || fail "IK answers"
  grep -q "^ARDOP_PLAN_RESPONSE: 10 recorded, 10 replayed, 0 differ$" "$tmp/replay.out" || fail "plan answers"
  grep -q "^replay: all outputs agree with the log$" "$tmp/replay.out" || fail "no summary line"
  echo "ok: a fresh ardop-motion gives the recorded answers (IK solutions and trajectories)"

  sed "s/^  L2: 0.22 /  L2: 0.221 /" "$source_dir/config/ardop.yaml" >"$tmp/longer.yaml"
  grep -q "^  L2: 0.221 " "$tmp/longer.yaml" || fail "could not write the changed description"
  start_motion --config "$tmp/longer.yaml"
  replay; code=$?
  kill -TERM $motion; wait $motion
  [ $code -eq 1 ] || fail "a changed robot replays: exit $code"
  grep -q "^first difference: ARDOP_IK_RESPONSE message 1 (log time [0-9.]* s), ardop.ik_response_t field solutions\[0\]\[[0-5]\]: recorded -\?[0-9.e-]*, replayed -\?[0-9.e-]* (tolerance 1e-09)$" "$tmp/replay.out" ||
    fail "the first difference is not named: $(head -2 "$tmp/replay.out")"
  echo "ok: a changed robot fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c1-120)..."

  replay --timeout 1; code=$?
  [ $code -eq 1 ] && grep -q "no answer within 1.0 s of input" "$tmp/replay.out" || fail "no process: exit $code"
  "$build/bin/ardop-replay" "$log" --inputs ARDOP_TRAJECTORY --outputs ARDOP_CONTROLLER_STATUS >"$tmp/replay.out" 2>&1; code=$?
  [ $code -eq 1 ] && grep -q "would move a robot" "$tmp/replay.out" || fail "motion command input: exit $code"
  echo "ok: a missing process and motion commands as input are refused"' replay "$build" "$tmp" "$log" "$source_dir"
