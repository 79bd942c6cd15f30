#!/usr/bin/env bash
# ardop-spy on an isolated bus: while joint states stream at 50 Hz, a plan
# response at 5 Hz, a heartbeat reporting drops, and malformed messages
# arrive, the table lists each channel with its type and a rate near the
# published one, counts the bodies that do not decode as decode errors, shows
# the drops the heartbeat reported, names unknown fingerprints "?", and
# never crashes; the channel mode prints decoded fields by name, nested types
# included; SIGTERM stops the spy cleanly.
set -euo pipefail
src=${ARDOP_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
build=${ARDOP_BUILD_DIR:-$src/build}
if [ "${ARDOP_IN_NETNS:-}" != 1 ]; then exec "$src/tools/netns-run" bash "$0" "$@"; fi

spy=$build/bin/ardop-spy
samples=$build/tests/lcm_samples
work=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/*.txt; do [ -f "$f" ] && { echo "--- $f"; cat "$f"; }; done
  exit 1
}

"$spy" --help | grep -q -- '--once' || fail "ardop-spy --help does not list its options"
if "$spy" --no-such-option >/dev/null 2>&1; then fail "ardop-spy accepted an unknown option"; fi

# Until every named spy's log says it subscribed ("N catalogue types; ..."):
# only then is a message sent to it sure to be seen. No fixed wait, which a
# busy machine could outlast (the spies' --duration runs from that point).
wait_subscribed() {
  local log
  for log in "$@"; do
    for _ in $(seq 300); do grep -q "catalogue types;" "$log" 2>/dev/null && break; sleep 0.1; done
    grep -q "catalogue types;" "$log" 2>/dev/null || fail "a spy did not subscribe within 30 s ($log)"
  done
}

# The streams run until the spies are done (killed on exit), so the table's
# rate window is always full of them, however late the spies start.
"$samples" stream --type joint_state_t --channel ARDOP_JOINT_STATE --rate 50 --duration 120 >/dev/null &
pids+=($!)
"$samples" stream --type plan_response_t --channel ARDOP_PLAN_RESPONSE --rate 5 --duration 120 >/dev/null &
pids+=($!)
# A process's heartbeat reporting 15 overwritten joint states and 1 bad IK request.
"$samples" stream --type heartbeat_t --channel ARDOP_HEALTH --rate 2 --duration 120 >/dev/null &
pids+=($!)
"$spy" ARDOP_JOINT_STATE --count 2 --duration 30 >"$work/joint_state.txt" 2>"$work/joint_state_log.txt" &
channel_pid=$!
"$spy" ARDOP_PLAN_RESPONSE --count 1 --duration 30 >"$work/plan.txt" 2>"$work/plan_log.txt" &
nested_pid=$!
"$spy" ARDOP_MALFORMED --count 3 --duration 30 >"$work/malformed.txt" 2>"$work/malformed_log.txt" &
malformed_pid=$!
wait_subscribed "$work/malformed_log.txt"
"$spy" --once --duration 3.5 >"$work/table.txt" 2>"$work/table_log.txt" &
table_pid=$!
wait_subscribed "$work/table_log.txt"
"$samples" garbage --channel ARDOP_GARBAGE --count 20 >/dev/null
"$samples" garbage --channel ARDOP_MALFORMED --count 20 --fingerprint-of joint_state_t >/dev/null

wait "$table_pid" || fail "ardop-spy --once exited with $?"
wait "$channel_pid" || fail "ardop-spy ARDOP_JOINT_STATE exited with $?"
wait "$nested_pid" || fail "ardop-spy ARDOP_PLAN_RESPONSE exited with $?"
wait "$malformed_pid" || fail "ardop-spy ARDOP_MALFORMED exited with $?"

# Table columns: CHANNEL TYPE RATE_HZ KB/S MSGS DEC_ERR SUB_ERR DROPPED
row() { awk -v c="$1" '$1 == c' "$work/table.txt"; }
read -r _ type rate _ msgs dec_err _ <<<"$(row ARDOP_JOINT_STATE)" || fail "no ARDOP_JOINT_STATE row"
[ "$type" = ardop.joint_state_t ] || fail "ARDOP_JOINT_STATE typed '$type'"
awk -v r="$rate" 'BEGIN { exit !(r >= 40 && r <= 60) }' || fail "ARDOP_JOINT_STATE at $rate Hz, published at 50"
[ "$dec_err" = 0 ] || fail "ARDOP_JOINT_STATE has $dec_err decode errors"
read -r _ type rate _ <<<"$(row ARDOP_PLAN_RESPONSE)" || fail "no ARDOP_PLAN_RESPONSE row"
[ "$type" = ardop.plan_response_t ] || fail "ARDOP_PLAN_RESPONSE typed '$type'"
awk -v r="$rate" 'BEGIN { exit !(r >= 4 && r <= 6) }' || fail "ARDOP_PLAN_RESPONSE at $rate Hz, published at 5"
read -r _ _ _ _ msgs dec_err _ <<<"$(row ARDOP_MALFORMED)" || fail "no ARDOP_MALFORMED row"
{ [ "$msgs" = 20 ] && [ "$dec_err" -ge 19 ]; } || fail "ARDOP_MALFORMED: $dec_err decode errors in $msgs messages"
read -r _ _ _ _ _ _ sub_err dropped <<<"$(row ARDOP_JOINT_STATE)"
[ "$dropped" = 15 ] || fail "ARDOP_JOINT_STATE: $dropped dropped, the heartbeat reported 15"
read -r _ _ _ _ _ _ sub_err dropped <<<"$(row ARDOP_IK_REQUEST)" || fail "no ARDOP_IK_REQUEST row"
[ "$sub_err" = 1 ] || fail "ARDOP_IK_REQUEST: $sub_err subscriber decode errors, the heartbeat reported 1"
row ARDOP_GARBAGE | grep -q '^ARDOP_GARBAGE  *? ' || fail "random bytes on ARDOP_GARBAGE not typed '?'"
row ARDOP_HEALTH | grep -q 'ardop.heartbeat_t' || fail "the spies' own heartbeats are not listed"

grep -q '^[0-9:.]* ARDOP_JOINT_STATE ardop.joint_state_t' "$work/joint_state.txt" || fail "no joint state header"
grep -qx '  name: \["left_s0", "left_s1", "left_s2", "head_pan"\]' "$work/joint_state.txt" || fail "joint names not printed"
grep -qx '  position: \[0.5, -1.25, 0.0625, 3\]' "$work/joint_state.txt" || fail "positions not printed"
grep -qx '  error_code: 0 (OK)' "$work/plan.txt" || fail "plan error code not printed with its name"
grep -qx '  trajectory:' "$work/plan.txt" || fail "nested trajectory not printed"
grep -qx '    joint_names: \["right_s0", "right_s1", "right_s2"\]' "$work/plan.txt" || fail "nested joint names not printed"
grep -q 'ARDOP_MALFORMED ardop.joint_state_t (.*): malformed' "$work/malformed.txt" || fail "malformed message not reported"

# A spy alone on the bus: the malformed messages it sees are its DEC_ERR, and
# its own heartbeat (which counts the same messages) adds nothing to SUB_ERR.
for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
"$spy" --once --duration 2.5 >"$work/alone.txt" 2>"$work/alone_log.txt" &
alone_pid=$!
wait_subscribed "$work/alone_log.txt"
"$samples" garbage --channel ARDOP_ALONE --count 6 --fingerprint-of joint_state_t >/dev/null
wait "$alone_pid" || fail "ardop-spy --once (alone) exited with $?"
read -r _ _ _ _ msgs dec_err sub_err _ <<<"$(awk '$1 == "ARDOP_ALONE"' "$work/alone.txt")" || fail "no ARDOP_ALONE row"
{ [ "$msgs" = 6 ] && [ "$dec_err" = 6 ] && [ "$sub_err" = 0 ]; } ||
  fail "ARDOP_ALONE: $msgs messages, DEC_ERR $dec_err, SUB_ERR $sub_err (expected 6, 6, 0)"

# SIGTERM: the live table stops cleanly with exit code 0.
"$spy" >/dev/null 2>"$work/term_log.txt" &
term_pid=$!
wait_subscribed "$work/term_log.txt"
kill -TERM "$term_pid"
wait "$term_pid" || fail "ardop-spy exited with $? on SIGTERM"
grep -q 'stopping on' "$work/term_log.txt" || fail "no clean stop logged on SIGTERM"
echo "PASS: ardop-spy table, channel printing and malformed input"
