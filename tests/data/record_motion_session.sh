#!/usr/bin/env bash
# Regenerates tests/data/motion_session.lcm, the log that tests/replay's
# motion replay test feeds back to ardop-motion: the demo's IK and planning
# requests (the paper's pick-and-place with handover) and ardop-motion's
# answers, recorded by lcm-logger on an isolated bus. Only the channels the
# replay needs are kept, so the file stays small.
#
#   tests/data/record_motion_session.sh [BUILD_DIR]
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$source_dir/build}" && pwd)
out=$source_dir/tests/data/motion_session.lcm
for binary in ardop-motion ardop-demo; do
  [ -x "$build/bin/$binary" ] || { echo "record: $build/bin/$binary is not built" >&2; exit 1; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$source_dir/tools/netns-run" bash -c '
  set -eu
  build=$1 tmp=$2
  lcm-logger --quiet -c "ARDOP_(IK|PLAN)_(REQUEST|RESPONSE)|ARDOP_JOINT_STATE|ARDOP_OCTOMAP|ARDOP_TRAJECTORY|ARDOP_ROBOT_DESCRIPTION" \
    "$tmp/session.lcm" 2>/dev/null & logger=$!
  "$build/bin/ardop-motion" 2>"$tmp/motion.log" & motion=$!
  "$build/tests/bus_probe" heartbeat ardop-motion --timeout 5 >/dev/null 2>&1
  "$build/bin/ardop-demo" >"$tmp/demo.out" 2>&1 || { cat "$tmp/demo.out"; exit 1; }
  sleep 0.3
  kill -TERM $motion $logger
  wait $motion $logger' record "$build" "$tmp"
mv "$tmp/session.lcm" "$out"
echo "record: $out ($(stat -c %s "$out") bytes)"
