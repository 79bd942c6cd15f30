#!/usr/bin/env bash
# ardop-motion answers real requests over LCM: starts build/bin/ardop-motion and
# the gtest client tests/motion_bus_client together on a private bus
# (tools/netns-run: a network namespace with multicast on loopback only).
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
exec "$source_dir/tools/netns-run" bash -c '
  set -u
  build=$1
  log=$(mktemp)
  "$build/bin/ardop-motion" 2>"$log" &
  pid=$!
  "$build/tests/motion_bus_client"
  code=$?
  if ! kill -0 $pid 2>/dev/null; then
    echo "FAIL: ardop-motion died:"; cat "$log"; code=1
  fi
  kill -TERM $pid 2>/dev/null
  wait $pid
  exit_code=$?
  if [ $exit_code -ne 0 ]; then echo "FAIL: ardop-motion exited $exit_code"; cat "$log"; code=1; fi
  rm -f "$log"
  exit $code' test_motion_process "$build"
