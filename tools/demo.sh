#!/usr/bin/env bash
# make demo: runs the showcase task on an isolated bus (tools/netns-run), with
# lcm-logger recording everything into logs/, and prints what happened and
# where the log is. Exits 0 only if the task succeeded. A process that dies at
# start is named, with the path of its stderr, and no replay hint is printed
# for a run that recorded nothing.
set -euo pipefail
build_dir=$(cd "${1:-build}" && pwd)
source_dir=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$source_dir/logs"
log="$source_dir/logs/demo-$(date -u +%Y%m%dT%H%M%SZ).lcm"

for binary in ardop-motion ardop-demo; do
  if [ ! -x "$build_dir/bin/$binary" ]; then
    echo "demo: $build_dir/bin/$binary is not built (run make)" >&2
    exit 1
  fi
done

set +e
"$source_dir/tools/netns-run" bash -c '
  set -u
  build=$1 log=$2
  pids=()
  stop_all() { kill -TERM "${pids[@]}" 2>/dev/null; wait "${pids[@]}" 2>/dev/null; }
  trap stop_all EXIT
  lcm-logger --quiet "$log" 2>"$log.logger.stderr" & pids+=($!)
  "$build/bin/ardop-motion" 2>"$log.motion.stderr" & motion=$!; pids+=($motion)
  sleep 0.3
  if ! kill -0 $motion 2>/dev/null; then
    echo "demo: ardop-motion failed at start; its stderr is in $log.motion.stderr:" >&2
    tail -n 5 "$log.motion.stderr" >&2
    exit 3
  fi
  "$build/bin/ardop-demo"
  status=$?
  if ! kill -0 $motion 2>/dev/null; then
    echo "demo: ardop-motion died during the run; its stderr is in $log.motion.stderr" >&2
    status=3
  fi
  sleep 0.5   # let the logger write the last answers
  exit $status' demo "$build_dir" "$log"
status=$?
set -e
echo
size=$(stat -c %s "$log" 2>/dev/null || echo 0)
if [ "$size" -gt 0 ]; then
  echo "demo: bus recorded in $log ($size bytes)"
  echo "demo: replay it with: lcm-logplayer $log   (or make logplayer-gui LOG=$log)"
else
  echo "demo: nothing was recorded (lcm-logger's stderr: $log.logger.stderr)" >&2
  status=${status/#0/1}
fi
echo "demo: the task was planned, not executed: running it on ardop-sim and ardop-controller is not wired into the demo yet"
exit $status
