#!/usr/bin/env bash
# Regenerates the logs tests/replay's vision core replay (ardop-replay --core
# vision) feeds back to ardop-vision's core, each a short lock-step session
# recorded by our simulator on an isolated bus:
#   tests/data/vision_session.lcm            scene pick_and_place (ball, cup,
#                                            strip), the head at vision.yaml's table_view;
#   tests/data/vision_tictactoe_session.lcm  scene tictactoe with an O and an
#                                            X token placed, the head aimed at the board.
# ardop-sim --fast (depth as lossless PNG and colour as JPEG, --compress; 2
# frames per simulated second; fixed noise seed and epoch) with
# ardop-controller (ARDOP_JOINT_STATE: the head pose) and ardop-vision, both
# on simulated time; replay_session_driver arms, points the head and waits
# for 4 frames after it settled. Kept: the camera, the joint states, the
# controller status (vision maps only while the servos are armed), the
# simulated clock, and what ardop-vision published (detections and map),
# about 1.5 MB each.
#
#   tests/data/record_vision_session.sh [BUILD_DIR]
#
# Rerun it after a deliberate change of the vision core (e.g. a faster map
# update that changes the map's bits, or a detector change) and commit the
# new logs with the change; `ctest -L replay` then passes again.
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$source_dir/build}" && pwd)
for binary in bin/ardop-sim bin/ardop-controller bin/ardop-vision tests/replay_session_driver; do
  [ -x "$build/$binary" ] || { echo "record: $build/$binary is not built" >&2; exit 1; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

record() {  # record OUT SCENE [driver options...]
  local out=$1 scene=$2
  shift 2
  "$source_dir/tools/netns-run" bash -c '
    set -eu
    build=$1 tmp=$2 scene=$3
    shift 3
    lcm-logger --quiet -c "KINECT_(DEPTH|RGB|INFO)|ARDOP_JOINT_STATE|ARDOP_CONTROLLER_STATUS|ARDOP_DETECTIONS|ARDOP_OCTOMAP|SIM_CLOCK|ARDOP_ROBOT_DESCRIPTION" \
      "$tmp/session.lcm" 2>/dev/null & logger=$!
    sleep 0.3
    "$build/bin/ardop-sim" --pty-link "$tmp/servo.pty" --fast --participants ardop-controller,ardop-vision \
      --scene "$scene" --compress --camera-rate 2 --seed 1 \
      --epoch-utime 1800000000000000 >"$tmp/sim.out" 2>"$tmp/sim.log" & sim=$!
    for _ in $(seq 100); do [ -e "$tmp/servo.pty" ] && break; sleep 0.1; done
    "$build/bin/ardop-controller" --port "$tmp/servo.pty" --no-realtime --sim-time 2>"$tmp/controller.log" & controller=$!
    "$build/bin/ardop-vision" --sim-time 2>"$tmp/vision.log" & vision=$!
    status=0
    "$build/tests/replay_session_driver" --sim-time --scenario vision --frames 4 "$@" 2>"$tmp/driver.log" || status=$?
    kill -TERM $vision $controller $sim 2>/dev/null || true
    wait $vision $controller $sim 2>/dev/null || true
    sleep 0.2
    kill -TERM $logger; wait $logger || true
    rm -f "$tmp/servo.pty"
    if [ $status -ne 0 ]; then cat "$tmp/driver.log" "$tmp/sim.log" "$tmp/vision.log" >&2; exit 1; fi' \
    record "$build" "$tmp" "$scene" "$@"
  mv "$tmp/session.lcm" "$out"
  echo "record: $out ($(stat -c %s "$out") bytes)"
}

record "$source_dir/tests/data/vision_session.lcm" "$source_dir/config/scenes/pick_and_place.yaml"
# Two tokens on the board, so the cells and the tokens' positions are replayed too.
sed 's/^  placed: \[\]/  placed: [{type: o, cell: [1, 1]}, {type: x, cell: [0, 2]}]/' \
  "$source_dir/config/scenes/tictactoe.yaml" >"$tmp/tictactoe.yaml"
grep -q "type: o, cell" "$tmp/tictactoe.yaml" || { echo "record: could not place the tokens" >&2; exit 1; }
record "$source_dir/tests/data/vision_tictactoe_session.lcm" "$tmp/tictactoe.yaml" --aim-board "$tmp/tictactoe.yaml"
