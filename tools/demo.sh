#!/usr/bin/env bash
# make demo: runs the showcase task on an isolated bus (tools/netns-run), with
# lcm-logger recording everything into logs/, and prints what happened and
# where the log is. Exits 0 only if the task succeeded.
set -euo pipefail
build_dir=$(cd "${1:-build}" && pwd)
source_dir=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$source_dir/logs"
log="$source_dir/logs/demo-$(date -u +%Y%m%dT%H%M%SZ).lcm"

set +e
"$source_dir/tools/netns-run" bash -c '
  set -u
  build=$1 log=$2
  pids=()
  stop_all() { kill -TERM "${pids[@]}" 2>/dev/null; wait "${pids[@]}" 2>/dev/null; }
  trap stop_all EXIT
  lcm-logger --quiet "$log" & pids+=($!)
  "$build/bin/ardop-motion" 2>"$log.motion.stderr" & pids+=($!)
  "$build/bin/ardop-demo"
  status=$?
  sleep 0.5   # let the logger write the last answers
  exit $status' demo "$build_dir" "$log"
status=$?
set -e
echo
echo "demo: bus recorded in $log ($(stat -c %s "$log") bytes)"
echo "demo: replay it with: lcm-logplayer $log   (or make logplayer-gui LOG=$log)"
exit $status
