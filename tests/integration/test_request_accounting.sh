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
  # Until ardop-motion is subscribed (its first heartbeat comes after) and the
  # logger records (ardop-motion'"'"'s heartbeats in its log): no fixed pause,
  # which a busy machine could outlast, losing requests before anyone listens.
  if ! "$build/tests/bus_probe" heartbeat ardop-motion --timeout 30 >/dev/null 2>&1; then
    echo "FAIL: no heartbeat from ardop-motion"; cat "$work/motion.log"; exit 1
  fi
  for _ in $(seq 300); do grep -qa ARDOP_HEALTH "$work/bus.lcm" 2>/dev/null && break; sleep 0.1; done
  grep -qa ARDOP_HEALTH "$work/bus.lcm" || { echo "FAIL: lcm-logger records nothing"; exit 1; }
  "$build/tests/request_flood" --count 10000 --rate 10000 2>"$work/flood.log" | tee "$work/out.txt"
  code=${PIPESTATUS[0]}
  kill -TERM $motion $logger; wait $motion $logger 2>/dev/null
  if [ $code -ne 0 ]; then cat "$work/flood.log" "$work/motion.log"; rm -rf "$work"; exit 1; fi
  received=$(sed -n "s/.*ardop-motion received \([0-9]*\).*/\1/p" "$work/out.txt")
  rm -rf "$work"
  if [ "$received" -lt 9900 ]; then echo "FAIL: only $received of 10000 requests arrived"; exit 1; fi
  echo "PASS: every request and answer accounted for; $received of 10000 arrived"' test_request_accounting "$build"
