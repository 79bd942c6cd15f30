#!/usr/bin/env bash
# Every ARDOP process (build/bin/ardop-*, but the offline tools ardop-ik,
# ardop-arm-design, ardop-workspace and ardop-calibrate-camera, and ardop-replay, a test driver that needs a log and a
# process under test: tests/replay_tool) keeps
# the process conventions: --help, a clear error for a bad option, a missing
# description and a missing multicast route, a heartbeat on the bus, and a
# clean exit 0 on SIGTERM and SIGINT. Runs on isolated buses only.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
netns_run=$source_dir/tools/netns-run
probe=$build/tests/bus_probe
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

processes=()
for binary in "$build"/bin/ardop-* "$probe"; do
  [ -x "$binary" ] || continue
  case $(basename "$binary") in ardop-ik | ardop-arm-design | ardop-workspace | ardop-replay | ardop-calibrate-camera) continue ;; esac
  processes+=("$binary")
done
echo "processes: ${processes[*]##*/}"
((${#processes[@]} > 0)) || { echo "FAIL: no processes built"; exit 1; }

for binary in "${processes[@]}"; do
  name=$(basename "$binary")
  failures_before=$failures
  args=()
  [ "$name" = bus_probe ] && args=(listen NOTHING --timeout 60)
  # The launcher needs a profile: an empty one, so it supervises nothing.
  [ "$name" = ardop-launch ] && args=(/dev/null --no-record --log-dir "$tmp/launch-logs")

  "$binary" --help >"$tmp/help" 2>&1 || fail "$name --help exits $?"
  grep -q -- --lcm-url "$tmp/help" && grep -q -- --config "$tmp/help" ||
    fail "$name --help does not list --lcm-url and --config"

  set +e
  "$binary" --no-such-option >"$tmp/out" 2>&1; code=$?
  set -e
  [ $code -eq 2 ] && grep -q -- --no-such-option "$tmp/out" || fail "$name bad option: exit $code"

  set +e
  "$binary" "${args[@]}" --config /nonexistent/robot.yaml --lcm-url memq:// >"$tmp/out" 2>&1; code=$?
  set -e
  [ $code -eq 1 ] && grep -q /nonexistent/robot.yaml "$tmp/out" ||
    fail "$name missing description: exit $code: $(cat "$tmp/out")"

  # A namespace with no multicast route: the well-known LCM start-up failure.
  set +e
  unshare --user --map-root-user --net "$binary" "${args[@]}" >"$tmp/out" 2>&1; code=$?
  set -e
  [ $code -eq 1 ] && grep -q "no multicast route" "$tmp/out" && grep -q "Fix:" "$tmp/out" &&
    [ "$(wc -l <"$tmp/out")" -eq 1 ] || fail "$name without route: exit $code: $(cat "$tmp/out")"

  # Generous deadlines (30 s to the first heartbeat, 30 s to exit): they only
  # detect a hang; a busy machine may start a process slowly.
  for sig in TERM INT; do
    set +e
    "$netns_run" bash -c '
      "$1" "${@:4}" 2>"$2/stderr" &
      pid=$!
      "$3" heartbeat "$(basename "$1")" --timeout 30 >/dev/null 2>&1 || { echo "no heartbeat"; kill -KILL $pid; exit 3; }
      kill -'"$sig"' $pid
      for _ in $(seq 300); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
      if kill -0 $pid 2>/dev/null; then echo "still running 30 s after SIG'"$sig"'"; kill -KILL $pid; exit 4; fi
      wait $pid' _ "$binary" "$tmp" "$probe" "${args[@]}" >"$tmp/out" 2>&1
    code=$?
    set -e
    [ $code -eq 0 ] && grep -q "stopping on" "$tmp/stderr" ||
      fail "$name SIG$sig: exit $code: $(cat "$tmp/out") $(tail -3 "$tmp/stderr")"
  done
  ((failures > failures_before)) || echo "ok: $name"
done
((failures == 0)) || { echo "$failures failure(s)"; exit 1; }
echo "all ${#processes[@]} processes keep the conventions"
