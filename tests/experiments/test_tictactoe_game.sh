#!/usr/bin/env bash
# ardop-tictactoe end to end in lock-step simulation on an isolated bus (its
# --sim re-runs it inside tools/netns-run): ardop-sim with the Tic-Tac-Toe
# scene, ardop-controller on its pty, ardop-motion and ardop-vision.
#  1. A scripted human (O in cells 0, 8, 2 through SIM_COMMAND) against the
#     perfect X: every human move is read by vision, every X is found by vision
#     in the human's hand near x_supply (held off it and turned), taken there
#     and laid in its cell (scored by the true pose, every other token
#     unmoved), no arm stalls (true joints against the estimate after every
#     move), and X wins with the moves perfect_move chooses.
#  2. An X supply out of the arm's reach (vision still sees the X there): the
#     game ends in an error with the planner's reason, the tally counts it and
#     the exit status is 1.
# Bad options are refused before anything starts.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
tool=$build/bin/ardop-tictactoe
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() {
  echo "FAIL: $*"
  cat "$tmp/out" 2>/dev/null
  tail -20 "$tmp/err" 2>/dev/null
  exit 1
}

set +e
"$tool" --lcm-url memq:// --games 0 >"$tmp/out" 2>"$tmp/err"; code=$?
[ $code -eq 1 ] && grep -q -- "--games must be 1..1000" "$tmp/err" || fail "--games 0: exit $code"
"$tool" --lcm-url memq:// --opponent script:9 >"$tmp/out" 2>"$tmp/err"; code=$?
[ $code -eq 1 ] && grep -q "is not a cell 0..8" "$tmp/err" || fail "--opponent script:9: exit $code"
"$tool" --sim --opponent human >"$tmp/out" 2>"$tmp/err"; code=$?
[ $code -eq 1 ] && grep -q -- "--opponent human is a real one" "$tmp/err" || fail "--sim --opponent human: exit $code"
set -e

# 1. A won game.
set +e
"$tool" --sim --fast --games 1 --opponent script:0,8,2 --seed 3 --run-dir "$tmp/run1" \
  >"$tmp/out" 2>"$tmp/err"
code=$?
set -e
[ $code -eq 0 ] || fail "scripted game: exit $code"
grep -q "^game 1/1 (script:0,8,2, human first): O 0, X 4, O 8, X 1, O 2, X 7 -> robot (X) won$" \
  "$tmp/out" || fail "scripted game: not the expected moves"
[ "$(tail -1 "$tmp/out")" = "tictactoe: 1 games, 1 won, 0 drawn, 0 lost, 0 errors" ] ||
  fail "last line: $(tail -1 "$tmp/out")"
grep -q "ardop-tictactoe.*INFO: vision: the handed-over X at " "$tmp/err" ||
  fail "scripted game: the X was not located by vision"
grep -q "^  tokens on the board moved at most [0-9.]* mm during the robot's moves$" "$tmp/out" ||
  fail "scripted game: no disturbance figure"
# No move ends with an arm truly away from the controller's estimate (the
# straight joint path up from the hanging start once stalled the arm on the
# board's edge, and vision then mapped the stalled arm).
if grep -q "the arm stalled" "$tmp/err"; then
  fail "scripted game: $(grep -m1 "the arm stalled" "$tmp/err")"
fi

# 2. The supply out of reach.
sed 's/^  position: \[0.31, 0.14, -0.68\].*/  position: [0.95, 0.14, -0.68]/' \
  "$source_dir/config/scenes/tictactoe.yaml" >"$tmp/far_supply.yaml"
grep -q "position: \[0.95, 0.14, -0.68\]" "$tmp/far_supply.yaml" || fail "scene edit"
set +e
"$tool" --sim --fast --games 1 --opponent script:0,8,2 --scene "$tmp/far_supply.yaml" \
  --run-dir "$tmp/run2" >"$tmp/out" 2>"$tmp/err"
code=$?
set -e
[ $code -eq 1 ] || fail "unreachable supply: exit $code"
grep -q "^  error: placing X in cell 4: over the X token: ardop-motion: " "$tmp/out" ||
  fail "unreachable supply: no planner reason"
[ "$(tail -1 "$tmp/out")" = "tictactoe: 1 games, 0 won, 0 drawn, 0 lost, 1 errors" ] ||
  fail "unreachable supply, last line: $(tail -1 "$tmp/out")"
echo "ok: a scripted game won end to end; an unreachable supply is an error"
