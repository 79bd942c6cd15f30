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

# Until lcm-logger has written a marker message on channel $1 to the log (it
# flushes every 100 ms): it is subscribed, and has everything published
# before the marker. No fixed wait, which a busy machine could outlast.
wait_logged() {
  for _ in $(seq 300); do
    "$samples" garbage --channel "$1" --count 1 >/dev/null
    grep -qa "$1" "$log" 2>/dev/null && return 0
    sleep 0.1
  done
  return 1
}

log=$work/roundtrip.lcm
lcm-logger -q -f "$log" &
logger_pid=$!
wait_logged LOGGER_READY || { echo "FAIL: lcm-logger recorded nothing in $log"; exit 1; }

"$samples" receive --prefix RT. --done RT_DONE --timeout 15 &
receiver_pid=$!
"$samples" publish --prefix RT. --done RT_DONE --min-rounds 10 --timeout 15
wait "$receiver_pid"

wait_logged LOGGER_DONE || { echo "FAIL: lcm-logger stopped recording"; exit 1; }
kill -INT "$logger_pid"
wait "$logger_pid" || true
logger_pid=
"$samples" check-log --prefix RT. --log "$log"
echo "PASS: every catalogue type crossed the bus and the log intact"
