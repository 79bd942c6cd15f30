#!/usr/bin/env bash
# Log replay of the motion service, on an isolated bus: record the demo task
# with lcm-logger, then start a fresh ardop-motion and re-ask it every
# recorded request (tests/replay/replay_motion.cpp); the answers must agree.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$source_dir/tools/netns-run" bash -c '
  set -u
  build=$1 tmp=$2
  lcm-logger --quiet "$tmp/session.lcm" & logger=$!
  "$build/bin/ardop-motion" 2>"$tmp/motion1.log" & motion=$!
  if ! "$build/bin/ardop-demo" >"$tmp/demo.out" 2>"$tmp/demo.log"; then
    echo "FAIL: ardop-demo failed:"; cat "$tmp/demo.out" "$tmp/demo.log"; kill -TERM $motion $logger; exit 1
  fi
  sleep 0.3
  kill -TERM $motion $logger; wait $motion $logger
  cat "$tmp/demo.out"
  # A fresh service, with no memory of the first run.
  "$build/bin/ardop-motion" 2>"$tmp/motion2.log" & motion=$!
  "$build/tests/bus_probe" heartbeat ardop-motion --timeout 5 >/dev/null 2>&1
  "$build/tests/replay_motion" "$tmp/session.lcm" 2>"$tmp/replay.log"
  status=$?
  kill -TERM $motion; wait $motion
  exit $status' replay "$build" "$tmp"
