#!/usr/bin/env bash
# Regenerates tests/data/controller_session.lcm, the log tests/replay's
# controller core replay (ardop-replay --core controller) feeds back to
# ardop-controller's core: a short lock-step session on an isolated bus,
# ardop-sim --fast --no-camera impersonating the servo board on its pty and
# ardop-controller --trace on simulated time; replay_session_driver arms,
# moves the head by joint target, runs a trajectory on the left arm, sends
# one the controller rejects, engages and releases the e-stop, arms again and
# disarms. Kept: the trace (every frame, tick and input taken), the inputs
# (ARDOP_TRAJECTORY, ARDOP_JOINT_TARGET, ARDOP_ARM, ARDOP_ESTOP) and the
# controller's status, a few hundred kB.
#
#   tests/data/record_controller_session.sh [BUILD_DIR]
#
# Rerun it after a deliberate change of the controller core or of the serial
# bridge and commit the new log with the change.
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$source_dir/build}" && pwd)
out=$source_dir/tests/data/controller_session.lcm
for binary in bin/ardop-sim bin/ardop-controller tests/replay_session_driver; do
  [ -x "$build/$binary" ] || { echo "record: $build/$binary is not built" >&2; exit 1; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$source_dir/tools/netns-run" bash -c '
  set -eu
  build=$1 tmp=$2
  lcm-logger --quiet -c "ARDOP_CONTROLLER_TRACE|ARDOP_TRAJECTORY|ARDOP_JOINT_TARGET|ARDOP_ARM|ARDOP_ESTOP|ARDOP_CONTROLLER_STATUS|ARDOP_ROBOT_DESCRIPTION" \
    "$tmp/session.lcm" 2>/dev/null & logger=$!
  sleep 0.3
  "$build/bin/ardop-sim" --pty-link "$tmp/servo.pty" --fast --participants ardop-controller --no-camera \
    --epoch-utime 1800000000000000 >"$tmp/sim.out" 2>"$tmp/sim.log" & sim=$!
  for _ in $(seq 100); do [ -e "$tmp/servo.pty" ] && break; sleep 0.1; done
  "$build/bin/ardop-controller" --port "$tmp/servo.pty" --no-realtime --sim-time --trace 2>"$tmp/controller.log" & controller=$!
  status=0
  "$build/tests/replay_session_driver" --sim-time --scenario controller 2>"$tmp/driver.log" || status=$?
  # The controller first: its session-end disarm is in the trace.
  kill -TERM $controller 2>/dev/null || true
  wait $controller 2>/dev/null || true
  kill -TERM $sim 2>/dev/null || true
  wait $sim 2>/dev/null || true
  sleep 0.2
  kill -TERM $logger; wait $logger || true
  if [ $status -ne 0 ]; then cat "$tmp/driver.log" "$tmp/controller.log" "$tmp/sim.log" >&2; exit 1; fi' \
  record "$build" "$tmp"
mv "$tmp/session.lcm" "$out"
echo "record: $out ($(stat -c %s "$out") bytes)"
