#!/usr/bin/env bash
# lcm-spy, started exactly as `make spy` starts it (tools/lcm-java.sh), under
# Xvfb on an isolated bus: it finds a Java class for at least every catalogue
# type ("Found N LCM types") and stays up, without an exception, while
# catalogue messages flow for a few seconds. Then the log player, started as
# `make logplayer-gui LOG=...` starts it, replays a log of that traffic onto
# the bus, where ardop-spy sees it.
set -euo pipefail
src=${ARDOP_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
build=${ARDOP_BUILD_DIR:-$src/build}
if [ "${ARDOP_IN_NETNS:-}" != 1 ]; then exec "$src/tools/netns-run" bash "$0" "$@"; fi

samples=$build/tests/lcm_samples
work=$(mktemp -d)
spy_pid=
player_pid=
logger_pid=
cleanup() {
  # Each GUI runs in its own process group (xvfb-run, Xvfb, java): stop all of it.
  if [ -n "$spy_pid" ]; then kill -TERM -- "-$spy_pid" 2>/dev/null || true; fi
  if [ -n "$player_pid" ]; then kill -TERM -- "-$player_pid" 2>/dev/null || true; fi
  if [ -n "$logger_pid" ]; then kill "$logger_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/*.txt; do [ -f "$f" ] && { echo "--- $f"; cat "$f"; }; done
  exit 1
}

command -v xauth >/dev/null || fail "xvfb-run needs xauth (apt-get install xauth)"

# True if a java process belongs to process group $1 (read from /proc, so no procps needed).
group_has_java() {
  local stat comm pgrp
  for stat in /proc/[0-9]*/stat; do
    read -r _ comm _ _ pgrp _ <"$stat" 2>/dev/null || continue
    [ "$comm" = "(java)" ] && [ "$pgrp" = "$1" ] && return 0
  done
  return 1
}

type_count=$(find "$src/lcmtypes" -maxdepth 1 -name '*.lcm' | wc -l)
setsid xvfb-run -a bash "$src/tools/lcm-java.sh" "$build" spy >"$work/spy.txt" 2>&1 &
spy_pid=$!

found=
# The JVM takes seconds to start on a busy machine: up to 90 s (a hang only).
for _ in $(seq 900); do
  found=$(sed -n 's/^Found \([0-9][0-9]*\) LCM types.*/\1/p' "$work/spy.txt" | head -1)
  [ -n "$found" ] && break
  kill -0 "$spy_pid" 2>/dev/null || fail "lcm-spy exited before listing its types"
  sleep 0.1
done
[ -n "$found" ] || fail "lcm-spy printed no 'Found N LCM types' within 90 s"
((found >= type_count)) || fail "lcm-spy found $found LCM types, the catalogue has $type_count"

lcm-logger -q -f "$work/traffic.lcm" &
logger_pid=$!
# Until the logger records (a marker in its log; it flushes every 0.1 s): no
# fixed pause, which a busy machine could outlast, leaving the log empty.
for _ in $(seq 300); do
  "$samples" garbage --channel LOGGER_READY --count 1 >/dev/null
  grep -qa LOGGER_READY "$work/traffic.lcm" 2>/dev/null && break
  sleep 0.1
done
grep -qa LOGGER_READY "$work/traffic.lcm" || fail "lcm-logger records nothing"
"$samples" stream --type joint_state_t --channel ARDOP_JOINT_STATE --rate 50 --duration 3 >/dev/null &
stream_pid=$!
"$samples" stream --type image_t --channel KINECT_RGB --rate 10 --duration 3 >/dev/null &
image_pid=$!
"$samples" stream --type plan_response_t --channel ARDOP_PLAN_RESPONSE --rate 5 --duration 3 >/dev/null
wait "$stream_pid" "$image_pid"

kill -0 "$spy_pid" 2>/dev/null || fail "lcm-spy died while messages flowed"
group_has_java "$spy_pid" || fail "no java process left in lcm-spy's group"
if grep -q 'Exception' "$work/spy.txt"; then fail "lcm-spy threw an exception"; fi
kill -TERM -- "-$spy_pid"
spy_pid=
kill -INT "$logger_pid"
wait "$logger_pid" || true
logger_pid=

setsid xvfb-run -a bash "$src/tools/lcm-java.sh" "$build" logplayer "$work/traffic.lcm" \
  >"$work/player.txt" 2>&1 &
player_pid=$!
# The Java GUI takes seconds to start on a busy machine: wait for the first
# replayed message (up to 90 s: seen taking over 30 s at a load of 10)
# instead of a fixed window.
"$build/bin/ardop-spy" ARDOP_JOINT_STATE --count 1 --duration 90 >"$work/replayed.txt" 2>/dev/null
kill -0 "$player_pid" 2>/dev/null || fail "the log player exited"
grep -q '^[0-9:.]* ARDOP_JOINT_STATE ardop.joint_state_t' "$work/replayed.txt" ||
  fail "the log player did not replay ARDOP_JOINT_STATE"
echo "PASS: lcm-spy found $found LCM types (catalogue: $type_count) and stayed up; the log player replays"
