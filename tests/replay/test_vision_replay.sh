#!/usr/bin/env bash
# ardop-vision's core replayed from tests/data/vision_session.lcm (ball and
# cup) and tests/data/vision_tictactoe_session.lcm (board and tokens)
# (regenerate both with tests/data/record_vision_session.sh): ardop-replay --core vision
# feeds the log's camera and joint-state messages to a fresh VisionService in
# the log's order and on its SIM_CLOCK, and every detection and map agrees
# with what ardop-vision published when the log was recorded. Then a changed
# behaviour fails with the first difference named: a ball radius 2 mm larger
# (the ball's position moves), a shorter map range (occupied voxels go
# missing), exact ray traversal (the same obstacles, other free space), an O
# token radius 5 mm larger (its measured size), and a tampered copy of the log
# (a recorded ball 5 mm off); a missing log is an error.
#
# Tolerances (vision_replay.hpp): detection positions and board corners 1 mm,
# sizes 2 mm, confidence 0.02, boxes 2 px, covariance 1e-6 m^2; counts,
# classes, cells and utimes exact; the map exact (same occupied voxels and the
# same binary tree). On the recording machine every number is bit-identical.
# No bus is used: the core runs inside ardop-replay.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
log=$source_dir/tests/data/vision_session.lcm
board_log=$source_dir/tests/data/vision_tictactoe_session.lcm
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for f in "$log" "$board_log"; do
  [ -s "$f" ] || { echo "FAIL: no $f (tests/data/record_vision_session.sh makes it)"; exit 1; }
done
fail() { echo "FAIL: $*"; cat "$tmp/replay.out"; exit 1; }
replay() {
  local code=0
  "$build/bin/ardop-replay" "$@" --core vision >"$tmp/replay.out" 2>"$tmp/replay.err" || code=$?
  return $code
}

for f in "$log" "$board_log"; do
  code=0; replay "$f" || code=$?
  [ $code -eq 0 ] || fail "$f does not replay: exit $code"
  grep -q "^ARDOP_DETECTIONS: \([1-9][0-9]*\) recorded, \1 replayed, 0 differ$" "$tmp/replay.out" || fail "detections"
  grep -q "^ARDOP_OCTOMAP: \([1-9][0-9]*\) recorded, \1 replayed, 0 differ$" "$tmp/replay.out" || fail "maps"
  grep -q "on the SIM_CLOCK clock" "$tmp/replay.out" || fail "the log's simulated clock was not used"
  grep -q "^replay: all outputs agree with the log$" "$tmp/replay.out" || fail "no summary line"
  echo "ok: $(basename "$f"): $(grep "^vision:" "$tmp/replay.out" | cut -c9- | tr '\n' ';')"
  # With every tolerance 0: bit-identical on the machine that recorded it.
  # Shown, not asserted: OpenCV picks SIMD code paths by CPU at run time, which
  # the stated tolerances exist for.
  code=0; replay "$f" --tolerance position=0 || code=$?
  if [ $code -eq 0 ]; then identical="bit-identical"; else identical="not bit-identical ($(grep "^first" "$tmp/replay.out"))"; fi
  echo "ok: $(basename "$f") with zero tolerances: $identical"
done
# What the logs hold: the objects of both scenes are replayed, not empty frames.
replay "$log"
grep -q "^vision: detections .*ball [1-9].*cup [1-9]" "$tmp/replay.out" || fail "no ball and cup in $log"
replay "$board_log"
grep -q "^vision: detections board [1-9].*token_o [1-9].*token_x [1-9].*; board found in [1-9]" "$tmp/replay.out" ||
  fail "no board and tokens in $board_log"

changed() {  # sed expression: a copy of vision.yaml with one setting changed
  sed "$1" "$source_dir/config/vision.yaml" >"$tmp/vision.yaml"
  ! cmp -s "$source_dir/config/vision.yaml" "$tmp/vision.yaml" || { echo "FAIL: '$1' changed nothing"; exit 1; }
}
number='-\?[0-9.e+-]*'
changed "s/radius: 0.03, /radius: 0.032,/"
code=0; replay "$log" --vision-config "$tmp/vision.yaml" || code=$?
[ $code -eq 1 ] || fail "a larger ball radius replays: exit $code"
grep -q "^first difference: ARDOP_DETECTIONS message [0-9]* (log time [0-9.]* s), ardop.detections_t field position\[[0-9]*\]\[[0-2]\]: recorded $number, replayed $number (tolerance 0.001) (detection [0-9]*: recorded [a-z_]*, replayed [a-z_]*)$" "$tmp/replay.out" ||
  fail "the first detection difference is not named: $(grep "^first" "$tmp/replay.out")"
echo "ok: ball radius +2 mm fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"

changed "s/^  max_range: 1.5 /  max_range: 1.2 /"
code=0; replay "$log" --vision-config "$tmp/vision.yaml" || code=$?
[ $code -eq 1 ] || fail "a shorter map range replays: exit $code"
grep -q "^first difference: ARDOP_OCTOMAP message [0-9]* (log time [0-9.]* s), frame utime [0-9]*: occupied voxels agree 0\.[0-9]* (needed 1.0000): [0-9]* recorded, [0-9]* replayed, [0-9]* common; first voxel occupied only in the recorded map: ($number, $number, $number) m$" "$tmp/replay.out" ||
  fail "the first map difference is not named: $(grep "^first" "$tmp/replay.out")"
echo "ok: map range 1.2 m fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"
# The same change passes when the stated agreement allows it.
code=0; replay "$log" --vision-config "$tmp/vision.yaml" --map-agreement 0.99 || code=$?
[ $code -eq 0 ] || fail "map agreement 0.99 not honoured: exit $code"

changed "s/exact_rays: false/exact_rays: true/"
code=0; replay "$log" --vision-config "$tmp/vision.yaml" || code=$?
[ $code -eq 1 ] && grep -q "^first difference: ARDOP_OCTOMAP message 1 .*: the same [0-9]* occupied voxels, but free space differs: voxel states agree 0\.[0-9]* over the map bounds$" "$tmp/replay.out" ||
  fail "exact rays (other free space): exit $code"
echo "ok: exact rays fail with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"

changed "s/token_o: {radius: 0.035,/token_o: {radius: 0.04,/"
code=0; replay "$board_log" --vision-config "$tmp/vision.yaml" || code=$?
[ $code -eq 1 ] || fail "a larger O token replays: exit $code"
grep -q "^first difference: ARDOP_DETECTIONS message [0-9]* (log time [0-9.]* s), ardop.detections_t field size\[[0-9]*\]\[[0-2]\]: recorded $number, replayed $number (tolerance 0.002) (detection [0-9]*: recorded token_o, replayed token_o)$" "$tmp/replay.out" ||
  fail "the token difference is not named: $(grep "^first" "$tmp/replay.out")"
echo "ok: O token radius +5 mm fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"

"$build/tests/tamper_log" "$log" "$tmp/tampered.lcm" --shift-detection 0.005 >/dev/null
code=0; replay "$tmp/tampered.lcm" || code=$?
[ $code -eq 1 ] || fail "a tampered log replays: exit $code"
grep -q "^first difference: ARDOP_DETECTIONS message [0-9]* (log time [0-9.]* s), ardop.detections_t field position\[0\]\[0\]: recorded $number, replayed $number (tolerance 0.001) (detection 0: recorded ball, replayed ball)$" "$tmp/replay.out" ||
  fail "the tampered detection is not named: $(grep "^first" "$tmp/replay.out")"
grep -q "^ARDOP_DETECTIONS: [0-9]* recorded, [0-9]* replayed, 1 differ$" "$tmp/replay.out" || fail "exactly one message differs"
echo "ok: a recorded ball moved 5 mm fails with: $(grep "^first difference" "$tmp/replay.out" | cut -c19-)"

code=0; replay "$tmp/missing.lcm" || code=$?
[ $code -eq 2 ] && grep -q "cannot open the LCM log" "$tmp/replay.err" || fail "a missing log: exit $code"
echo "ok: a missing log is an error (exit 2)"
