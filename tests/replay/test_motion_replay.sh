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
  # No fixed pauses around the recording, which a busy machine could outlast
  # (the log would miss the first requests or the last answers):
  # the logger records before the demo asks anything (a heartbeat in the log),
  # and a marker sent after the demo ended is in the log, so is all before it.
  wait_logged() {  # PATTERN [CHANNEL to publish a marker on]
    for _ in $(seq 300); do
      if [ -n "${2:-}" ]; then "$build/tests/lcm_samples" garbage --channel "$2" --count 1 >/dev/null; fi
      grep -qa "$1" "$tmp/session.lcm" 2>/dev/null && return 0
      sleep 0.1
    done
    echo "FAIL: lcm-logger did not record $1"; kill -TERM $motion $logger; exit 1
  }
  lcm-logger --quiet "$tmp/session.lcm" & logger=$!
  "$build/bin/ardop-motion" 2>"$tmp/motion1.log" & motion=$!
  wait_logged ARDOP_HEALTH
  if ! "$build/bin/ardop-demo" >"$tmp/demo.out" 2>"$tmp/demo.log"; then
    echo "FAIL: ardop-demo failed:"; cat "$tmp/demo.out" "$tmp/demo.log"; kill -TERM $motion $logger; exit 1
  fi
  wait_logged SESSION_END_MARK SESSION_END_MARK
  kill -TERM $motion $logger; wait $motion $logger
  cat "$tmp/demo.out"
  # A fresh service, with no memory of the first run.
  "$build/bin/ardop-motion" 2>"$tmp/motion2.log" & motion=$!
  "$build/tests/bus_probe" heartbeat ardop-motion --timeout 30 >/dev/null 2>&1
  "$build/tests/replay_motion" "$tmp/session.lcm" 2>"$tmp/replay.log"
  status=$?
  kill -TERM $motion; wait $motion
  exit $status' replay "$build" "$tmp"
