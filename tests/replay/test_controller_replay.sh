#!/usr/bin/env bash
# ardop-controller's core replayed from tests/data/controller_session.lcm
# (regenerate it with tests/data/record_controller_session.sh; recorded with
# ardop-controller --trace): ardop-replay --core controller gives a fresh
# Controller the traced ticks, the board's STATUS frames and the logged
# inputs at the traced times, and the ARM and SET_TARGETS frames it makes the
# serial bridge write are byte for byte the frames the trace says were
# written. Then a changed behaviour fails with the first difference named: a
# lower jerk limit in the robot description (the head's target filter moves
# differently), a tampered copy of the log (one written pulse 3 half-us off),
# a trace with a lost message, and a log without a trace.
#
# Tolerance: none. The core is deterministic double arithmetic on the same
# inputs at the same (traced) times, so every pulse is identical; a pulse
# tolerance (--pulse-tolerance) exists for another compiler or CPU whose
# rounding could move a pulse at a .5 boundary by one unit. No bus is used.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
log=$source_dir/tests/data/controller_session.lcm
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ -s "$log" ] || { echo "FAIL: no $log (tests/data/record_controller_session.sh makes it)"; exit 1; }
fail() { echo "FAIL: $*"; cat "$tmp/replay.out"; exit 1; }
replay() {
  local code=0
  "$build/bin/ardop-replay" "$@" --core controller >"$tmp/replay.out" 2>"$tmp/replay.err" || code=$?
  return $code
}

code=0; replay "$log" || code=$?
[ $code -eq 0 ] || fail "the recorded session does not replay: exit $code"
grep -q "^SET_TARGETS frames: \([1-9][0-9][0-9][0-9]*\) recorded, \1 replayed, 0 differ$" "$tmp/replay.out" || fail "SET_TARGETS frames"
# Armed twice and disarmed twice (the e-stop's disarm, then the last one): at
# least 4 ARM frames (more when an ARM was sent again after a late reply).
grep -q "^ARM frames: \([4-9]\|[1-9][0-9]\) recorded, \1 replayed, 0 differ$" "$tmp/replay.out" || fail "ARM frames"
grep -q "largest pulse difference 0 half-us$" "$tmp/replay.out" || fail "pulses not identical"
grep -q "^replay: all outputs agree with the log$" "$tmp/replay.out" || fail "no summary line"
echo "ok: $(grep "^controller:" "$tmp/replay.out")"

sed "s/^  jerk: 40.0/  jerk: 30.0/" "$source_dir/config/ardop.yaml" >"$tmp/ardop.yaml"
cp "$source_dir/config/controller.yaml" "$tmp/"
! cmp -s "$source_dir/config/ardop.yaml" "$tmp/ardop.yaml" || fail "could not write the changed description"
code=0; replay "$log" --config "$tmp/ardop.yaml" || code=$?
[ $code -eq 1 ] || fail "a changed jerk limit replays: exit $code"
grep -q "^first difference: ARDOP_CONTROLLER_TRACE message [0-9]* (log time [0-9.]* s), tick utime [0-9]*, SET_TARGETS target_half_us\[1[45]\] (head_\(pan\|tilt\)): recorded [0-9]*, replayed [0-9]* (tolerance 0 half-us)$" "$tmp/replay.out" ||
  fail "the first frame difference is not named: $(grep "^first" "$tmp/replay.out")"
echo "ok: jerk limit 30 rad/s^3 fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"

"$build/tests/tamper_log" "$log" "$tmp/tampered.lcm" --bump-target 3 --channel 14 >/dev/null
code=0; replay "$tmp/tampered.lcm" || code=$?
[ $code -eq 1 ] || fail "a tampered log replays: exit $code"
grep -q "^first difference: ARDOP_CONTROLLER_TRACE message [0-9]* (log time [0-9.]* s), tick utime [0-9]*, SET_TARGETS target_half_us\[14\] (head_pan): recorded \([0-9]*\), replayed [0-9]* (tolerance 0 half-us)$" "$tmp/replay.out" ||
  fail "the tampered frame is not named: $(grep "^first" "$tmp/replay.out")"
grep -q "^SET_TARGETS frames: [0-9]* recorded, [0-9]* replayed, 1 differ$" "$tmp/replay.out" || fail "exactly one frame differs"
echo "ok: a written pulse 3 half-us off fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"
code=0; replay "$tmp/tampered.lcm" --pulse-tolerance 3 || code=$?
[ $code -eq 0 ] || fail "--pulse-tolerance 3 not honoured: exit $code"

"$build/tests/tamper_log" "$log" "$tmp/lost.lcm" --drop-trace-event 500 >/dev/null
code=0; replay "$tmp/lost.lcm" || code=$?
[ $code -eq 1 ] && grep -q "^first difference: ARDOP_CONTROLLER_TRACE message 500 .*: trace sequence 500 after 498: trace messages were lost, the replay cannot follow$" "$tmp/replay.out" ||
  fail "a lost trace message: exit $code"
echo "ok: a lost trace message is named"

code=0; replay "$source_dir/tests/data/motion_session.lcm" || code=$?
[ $code -eq 1 ] && grep -q "the log has no ARDOP_CONTROLLER_TRACE (record it with ardop-controller --trace)" "$tmp/replay.out" ||
  fail "a log without a trace: exit $code"
echo "ok: a log without a trace is refused"
