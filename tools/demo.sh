#!/usr/bin/env bash
# make demo: the paper's pick-and-place with handover (section 3.2), done once
# by the robot in simulation: ardop-pick-place --sim --fast starts ardop-sim,
# ardop-controller, ardop-motion and ardop-vision on an isolated bus
# (lock-step: as fast as the machine allows), vision finds ball and cup, the
# left arm hands the ball over on the stand, the right arm drops it into the
# cup. lcm-logger records the whole bus into logs/demo-<time>.lcm; PNGs of the
# start, the handover and the drop (overview and Kinect view) and every
# process's log go to logs/demo-<time>/. Exits 0 only if the ball ends in the cup.
set -euo pipefail
build_dir=$(cd "${1:-build}" && pwd)
source_dir=$(cd "$(dirname "$0")/.." && pwd)
stamp=$(date -u +%Y%m%dT%H%M%SZ)
mkdir -p "$source_dir/logs"
log="$source_dir/logs/demo-$stamp.lcm"
dir="$source_dir/logs/demo-$stamp"
mkdir -p "$dir"

for binary in ardop-pick-place ardop-sim ardop-controller ardop-motion ardop-vision; do
  if [ ! -x "$build_dir/bin/$binary" ]; then
    echo "demo: $build_dir/bin/$binary is not built (run make)" >&2
    exit 1
  fi
done
command -v lcm-logger >/dev/null || { echo "demo: lcm-logger is not installed (tools/deps.sh)" >&2; exit 1; }

set +e
"$source_dir/tools/netns-run" "$build_dir/bin/ardop-pick-place" --sim --fast --camera-rate 2 \
  --config "$source_dir/config/ardop.yaml" --record "$log" --snapshot "$dir" \
  --run-dir "$dir/processes" 2>"$dir/ardop-pick-place.log"
status=$?
set -e
echo
size=$(stat -c %s "$log" 2>/dev/null || echo 0)
if [ "$size" -gt 0 ]; then
  echo "demo: bus recorded in $log ($size bytes)"
  echo "demo: replay it with: lcm-logplayer $log   (or make logplayer-gui LOG=$log)"
else
  echo "demo: nothing was recorded (lcm-logger's log: $dir/processes/lcm-logger.log)" >&2
  [ $status -eq 0 ] && status=1
fi
for shot in start handover drop; do
  if [ -f "$dir/${shot}_overview.png" ]; then
    echo "demo: $shot: $dir/${shot}_overview.png (Kinect view: ${shot}_kinect_rgb.png)"
  else
    echo "demo: no $shot snapshot in $dir" >&2
  fi
done
echo "demo: the processes' logs are in $dir/processes/, ardop-pick-place's in $dir/ardop-pick-place.log"
if [ $status -ne 0 ]; then
  echo "demo: FAILED (ardop-pick-place exit $status); its log ends:" >&2
  tail -n 5 "$dir/ardop-pick-place.log" >&2
fi
exit $status
