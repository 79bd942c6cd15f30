#!/usr/bin/env bash
# Requests lost under load are visible: 10,000 IK requests in about 1 s to
# ardop-motion on an isolated bus (with lcm-logger recording, the load that
# lost up to 41 % before). Every request is either received by ardop-motion or
# counted in its heartbeat's kernel_drops; every answer is either received or
# counted in the requester's kernel_drops; and the runtime's 4 MiB receive
# buffer keeps the loss under 1 %.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
exec "$source_dir/tools/netns-run" bash -c '
  set -u
  build=$1
  work=$(mktemp -d)
  "$build/bin/ardop-motion" 2>"$work/motion.log" &
  motion=$!
  lcm-logger --quiet "$work/bus.lcm" &
  logger=$!
  sleep 1
  "$build/tests/request_flood" --count 10000 --rate 10000 2>"$work/flood.log" | tee "$work/out.txt"
  code=${PIPESTATUS[0]}
  kill -TERM $motion $logger; wait $motion $logger 2>/dev/null
  if [ $code -ne 0 ]; then cat "$work/flood.log" "$work/motion.log"; rm -rf "$work"; exit 1; fi
  received=$(sed -n "s/.*ardop-motion received \([0-9]*\).*/\1/p" "$work/out.txt")
  rm -rf "$work"
  if [ "$received" -lt 9900 ]; then echo "FAIL: only $received of 10000 requests arrived"; exit 1; fi
  echo "PASS: every request and answer accounted for; $received of 10000 arrived"' test_request_accounting "$build"
