#!/usr/bin/env bash
# tools/launch.sh on an isolated bus: the profile's processes come up (their
# heartbeats arrive), SIGTERM to the launcher stops them all cleanly, and a
# process that dies takes the launcher down with a line saying which one.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$source_dir/tools/netns-run" bash -c '
  set -u
  source_dir=$1 build=$2 tmp=$3
  probe=$build/tests/bus_probe
  fail() { echo "FAIL: $*"; cat "$tmp/launch.log"; exit 1; }
  # Other tests may run ardop-motion at the same time (same pid namespace): use our own pid.
  motion_pid() { sed -n "s/^launch: started motion (pid \([0-9]*\)).*/\1/p" "$tmp/launch.log"; }

  bash "$source_dir/tools/launch.sh" motion "$build" 2>"$tmp/launch.log" & launcher=$!
  "$probe" heartbeat ardop-motion --timeout 5 >/dev/null 2>&1 || fail "no heartbeat from ardop-motion"
  kill -TERM $launcher
  wait $launcher; code=$?
  [ $code -eq 0 ] || fail "launcher exit $code after SIGTERM"
  kill -0 "$(motion_pid)" 2>/dev/null && fail "ardop-motion still running after the launcher stopped"
  grep -q "stopping on" "$tmp/launch.log" || fail "ardop-motion did not stop cleanly"
  echo "ok: SIGTERM stops the profile cleanly"

  bash "$source_dir/tools/launch.sh" motion "$build" 2>"$tmp/launch.log" & launcher=$!
  "$probe" heartbeat ardop-motion --timeout 5 >/dev/null 2>&1 || fail "no heartbeat the second time"
  kill -KILL "$(motion_pid)"
  wait $launcher; code=$?
  [ $code -eq 1 ] || fail "launcher exit $code after a process died"
  grep -q "launch: motion (pid [0-9]*) exited" "$tmp/launch.log" || fail "the dead process was not named"
  echo "ok: a dead process is reported and stops the launcher"

  set +e
  bash "$source_dir/tools/launch.sh" no_such_profile "$build" 2>"$tmp/launch.log"; code=$?
  [ $code -eq 2 ] || fail "unknown profile: exit $code"
  echo "ok: an unknown profile is refused"' launch "$source_dir" "$build" "$tmp"
