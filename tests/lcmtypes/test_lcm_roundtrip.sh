#!/usr/bin/env bash
# Round trip of every catalogue type through real LCM on an isolated bus: one
# process publishes a sample of each type on RT.<type>, another receives and
# checks each one byte for byte and through the generated decoder, while
# lcm-logger records the bus; then the log is read back with lcm::LogFile and
# every recorded message must be intact and every type present.
set -euo pipefail
src=${ARDOP_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
build=${ARDOP_BUILD_DIR:-$src/build}
if [ "${ARDOP_IN_NETNS:-}" != 1 ]; then exec "$src/tools/netns-run" bash "$0" "$@"; fi

samples=$build/tests/lcm_samples
work=$(mktemp -d)
logger_pid=
cleanup() {
  if [ -n "$logger_pid" ]; then kill "$logger_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

log=$work/roundtrip.lcm
lcm-logger -q -f "$log" &
logger_pid=$!
for _ in $(seq 100); do [ -f "$log" ] && break; sleep 0.05; done
[ -f "$log" ] || { echo "FAIL: lcm-logger did not create $log"; exit 1; }
sleep 0.3  # the logger subscribes just after creating its file

"$samples" receive --prefix RT. --done RT_DONE --timeout 15 &
receiver_pid=$!
"$samples" publish --prefix RT. --done RT_DONE --min-rounds 10 --timeout 15
wait "$receiver_pid"

kill -INT "$logger_pid"
wait "$logger_pid" || true
logger_pid=
"$samples" check-log --prefix RT. --log "$log"
echo "PASS: every catalogue type crossed the bus and the log intact"
