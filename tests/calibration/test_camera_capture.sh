#!/usr/bin/env bash
# ardop-camera-capture on an isolated bus: ardop-sim renders the pick-and-place
# scene in real time; the capture saves 3 KINECT_RGB frames as 640 x 480 PNGs,
# one every 0.3 s, lists them in shots.txt and exits 0 by itself.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$source_dir/tools/netns-run" bash -c '
  set -euo pipefail
  "$1/bin/ardop-sim" --scene "$2/config/scenes/pick_and_place.yaml" --duration 30 2>"$3/sim.log" >/dev/null &
  sim=$!
  trap "kill $sim 2>/dev/null || true; wait $sim 2>/dev/null || true" EXIT
  timeout 60 "$1/bin/ardop-camera-capture" --dir "$3/shots" --count 3 --every 0.3 2>"$3/capture.log"
' _ "$build" "$source_dir" "$tmp" || { echo "FAIL: capture exit $?"; cat "$tmp"/*.log; exit 1; }
fail=0
for k in 000 001 002; do
  f=$tmp/shots/shot_$k.png
  [ -s "$f" ] || { echo "FAIL: $f missing"; fail=1; continue; }
  size=$(python3 -c 'import struct,sys; d=open(sys.argv[1],"rb").read(24); print(*struct.unpack(">II", d[16:24]))' "$f")
  [ "$size" = "640 480" ] || { echo "FAIL: $f is $size"; fail=1; }
done
[ "$(wc -l <"$tmp/shots/shots.txt")" -eq 3 ] || { echo "FAIL: shots.txt"; cat "$tmp/shots/shots.txt"; fail=1; }
# No controller runs: the head angles are unknown, written as nan.
grep -q "^shot_000.png [0-9]* nan nan$" "$tmp/shots/shots.txt" || { echo "FAIL: shots.txt format"; cat "$tmp/shots/shots.txt"; fail=1; }
grep -q "shot 3/3" "$tmp/capture.log" || { echo "FAIL: log"; cat "$tmp/capture.log"; fail=1; }
[ $fail -eq 0 ] && echo "ok: 3 shots"
exit $fail
