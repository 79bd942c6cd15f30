#!/usr/bin/env bash
# Regenerates tests/data/vision_session.lcm, the log tests/replay's vision
# core replay (ardop-replay --core vision) feeds back to ardop-vision's core:
# a short lock-step session recorded by our simulator on an isolated bus.
# ardop-sim --fast (scene pick_and_place: ball, cup, strip on the table;
# depth as lossless PNG and colour as JPEG, --compress; 2 frames per
# simulated second) with ardop-controller (ARDOP_JOINT_STATE: the head pose)
# and ardop-vision, both on simulated time; replay_session_driver arms, points
# the head at the table and waits for 4 frames. Kept: the camera, the joint
# states, the simulated clock, and what ardop-vision published (detections
# and map), about 2-3 MB.
#
#   tests/data/record_vision_session.sh [BUILD_DIR]
#
# Rerun it after a deliberate change of the vision core (e.g. a faster map
# update that changes the map's bits, or a detector change) and commit the
# new log with the change; `ctest -L replay` then passes again.
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$source_dir/build}" && pwd)
out=$source_dir/tests/data/vision_session.lcm
for binary in bin/ardop-sim bin/ardop-controller bin/ardop-vision tests/replay_session_driver; do
  [ -x "$build/$binary" ] || { echo "record: $build/$binary is not built" >&2; exit 1; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$source_dir/tools/netns-run" bash -c '
  set -eu
  build=$1 tmp=$2 source_dir=$3
  lcm-logger --quiet -c "KINECT_(DEPTH|RGB|INFO)|ARDOP_JOINT_STATE|ARDOP_DETECTIONS|ARDOP_OCTOMAP|SIM_CLOCK|ARDOP_ROBOT_DESCRIPTION" \
    "$tmp/session.lcm" 2>/dev/null & logger=$!
  sleep 0.3
  "$build/bin/ardop-sim" --pty-link "$tmp/servo.pty" --fast --participants ardop-controller,ardop-vision \
    --scene "$source_dir/config/scenes/pick_and_place.yaml" --compress --camera-rate 2 --seed 1 \
    --epoch-utime 1800000000000000 >"$tmp/sim.out" 2>"$tmp/sim.log" & sim=$!
  for _ in $(seq 100); do [ -e "$tmp/servo.pty" ] && break; sleep 0.1; done
  "$build/bin/ardop-controller" --port "$tmp/servo.pty" --no-realtime --sim-time 2>"$tmp/controller.log" & controller=$!
  "$build/bin/ardop-vision" --sim-time 2>"$tmp/vision.log" & vision=$!
  status=0
  "$build/tests/replay_session_driver" --sim-time --scenario vision --frames 4 2>"$tmp/driver.log" || status=$?
  kill -TERM $vision $controller $sim 2>/dev/null || true
  wait $vision $controller $sim 2>/dev/null || true
  sleep 0.2
  kill -TERM $logger; wait $logger || true
  if [ $status -ne 0 ]; then cat "$tmp/driver.log" "$tmp/sim.log" "$tmp/vision.log" >&2; exit 1; fi' \
  record "$build" "$tmp" "$source_dir"
mv "$tmp/session.lcm" "$out"
echo "record: $out ($(stat -c %s "$out") bytes)"
