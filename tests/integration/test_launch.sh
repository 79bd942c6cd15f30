#!/usr/bin/env bash
# ardop-launch on an isolated bus (tools/netns-run): a profile starts and its
# processes' heartbeats show in the status lines; a killed on-failure process
# is restarted with a doubling backoff; a manual one is left down with the
# command to restart it; a `never` one stops the profile; SIGTERM stops every
# process cleanly and leaves an LCM log of the bus; missing binaries, --only
# and unknown profiles get clear errors; tools/launch.sh wraps it.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$source_dir/tools/netns-run" bash -c '
  set -u
  source_dir=$1 build=$2 tmp=$3
  launch=$build/bin/ardop-launch probe=$build/tests/bus_probe
  fail() { echo "FAIL: $*"; echo "--- launcher stderr:"; cat "$tmp/launch.err"; exit 1; }
  # The pid of the newest start of a process, from the launcher log.
  pid_of() { sed -n "s/.* started $1 (pid \([0-9]*\).*/\1/p" "$tmp/launch.err" | tail -1; }
  # Deadlines are generous (30 s): they only detect a hang, never a busy machine.
  wait_for_line() {  # PATTERN SECONDS
    for _ in $(seq $((${2} * 10))); do grep -q -- "$1" "$tmp/launch.err" && return 0; sleep 0.1; done
    return 1
  }
  # Until the newest status block (its last 3 lines: header, motion, idle)
  # matches every pattern given.
  wait_for_status() {  # PATTERN...
    local pattern ok
    for _ in $(seq 300); do
      ok=1
      for pattern in "$@"; do tail -3 "$tmp/status.out" | grep -q -- "$pattern" || ok=0; done
      ((ok)) && return 0
      sleep 0.1
    done
    return 1
  }
  # Seconds of the HH:MM:SS.mmm timestamp of the first line matching a pattern
  # (a gap between two of them is taken modulo a day: a run may pass midnight).
  time_of() { grep -m1 -- "$1" "$tmp/launch.err" | awk "{split(substr(\$1, 12, 12), t, \":\"); print t[1] * 3600 + t[2] * 60 + t[3]}"; }

  cat >"$tmp/supervised.yaml" <<PROFILE
description: motion restarted on failure, an idle process restarted by hand
processes:
  - name: motion
    binary: ardop-motion
    restart: on-failure
    ready: heartbeat
    backoff_initial_s: 0.4
    backoff_max_s: 5
  - name: idle
    binary: /bin/sleep
    args: ["600"]
    restart: manual
PROFILE

  "$launch" "$tmp/supervised.yaml" --log-dir "$tmp/logs" --status-period 0.3 \
    >"$tmp/status.out" 2>"$tmp/launch.err" & launcher=$!
  "$probe" heartbeat ardop-motion --timeout 30 >/dev/null 2>&1 || fail "no heartbeat from ardop-motion"
  wait_for_line "started idle" 30 || fail "idle was not started after motion was ready"
  first=$(pid_of motion) idle=$(pid_of idle)
  wait_for_status "motion *running *pid $first *restarts 0 *heartbeat [0-9.]* s ago: running" ||
    fail "no status line with motion running and its heartbeat: $(tail -3 "$tmp/status.out")"
  echo "ok: the profile starts, the status line shows the heartbeat"

  kill -KILL "$first"
  wait_for_line "started motion (pid [0-9]*, restart 1)" 30 || fail "motion not restarted"
  grep -q "motion killed by signal 9 (SIGKILL) after .* restarting in 0.40 s" "$tmp/launch.err" ||
    fail "first restart not after 0.4 s"
  second=$(pid_of motion)
  [ "$second" != "$first" ] || fail "same pid after restart"
  "$probe" heartbeat ardop-motion --timeout 30 >/dev/null 2>&1 || fail "no heartbeat after the restart"
  sleep 0.5
  kill -KILL "$second"
  wait_for_line "started motion (pid [0-9]*, restart 2)" 30 || fail "motion not restarted twice"
  grep -q "restarting in 0.80 s" "$tmp/launch.err" || fail "the backoff did not double"
  gap=$(awk -v a="$(time_of "restarting in 0.80 s")" -v b="$(time_of "restart 2)")" "BEGIN {print (b - a + 86400) % 86400}")
  awk -v g="$gap" "BEGIN {exit !(g >= 0.75 && g < 2.0)}" || fail "second restart came after $gap s, not 0.8 s"
  echo "ok: a killed process is restarted, the backoff doubles (0.4 s, then 0.8 s; measured $gap s)"

  kill -TERM "$idle"
  wait_for_line "idle killed by signal 15 (SIGTERM) .* left down (policy manual). Start it by hand: /bin/sleep 600" 30 ||
    fail "the manual process was not reported with its command"
  sleep 1.2
  grep -q "started idle (pid [0-9]*, restart" "$tmp/launch.err" && fail "the manual process was restarted"
  wait_for_status "idle *down .*restarts 0 .*last: killed by signal 15" "motion *running .*restarts 2" ||
    fail "status does not show idle down and motion running with 2 restarts: $(tail -3 "$tmp/status.out")"
  echo "ok: a manual process is left down with the command to restart it; the rest keep running"

  third=$(pid_of motion) recorder=$(pid_of recorder)
  kill -TERM $launcher
  wait $launcher; code=$?
  [ $code -eq 0 ] || fail "launcher exit $code after SIGTERM"
  kill -0 "$third" 2>/dev/null && fail "ardop-motion still running after the launcher stopped"
  kill -0 "$recorder" 2>/dev/null && fail "lcm-logger still running after the launcher stopped"
  run_dir=$(sed -n "s/.*logs in \([^,]*\),.*/\1/p" "$tmp/launch.err")
  grep -q "stopping on Terminated" "$run_dir/motion.log" || fail "ardop-motion did not stop cleanly"
  log=$(sed -n "s/.*INFO: bus recorded in \(.*\)/\1/p" "$tmp/launch.err")
  [ -s "$log" ] && grep -q -a ARDOP_HEALTH "$log" || fail "no bus log with heartbeats at $log"
  [ "$(grep -c "ardop-motion.* INFO: running" "$run_dir/motion.log")" -eq 3 ] ||
    fail "motion.log does not hold the three runs"
  echo "ok: SIGTERM stops everything cleanly; the bus is recorded in $(basename "$log")"

  cat >"$tmp/critical.yaml" <<PROFILE
record: false
processes:
  - name: motion
    binary: ardop-motion
  - name: crash
    binary: /bin/sh
    args: [-c, "sleep 1; exit 3"]
    restart: never
PROFILE
  timeout 20 "$launch" "$tmp/critical.yaml" --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 1 ] || fail "a never process exited: launcher exit $code"
  grep -q "crash exited with status 3 after [1-9][0-9]*\.[0-9] s (policy never): stopping the profile" "$tmp/launch.err" ||
    fail "the never process was not named"
  grep -q "stopped motion (pid [0-9]*): exited with status 0" "$tmp/launch.err" || fail "motion not stopped cleanly"
  echo "ok: a never process that exits stops the profile (exit 1)"

  cat >"$tmp/ready.yaml" <<"PROFILE"
record: false
processes:
  - name: maker
    binary: /bin/sh
    args: [-c, "sleep 0.6; touch ${run_dir}/made; exec sleep 600"]
    ready: "file:${run_dir}/made"
  - name: follower
    binary: /bin/sleep
    args: ["600"]
PROFILE
  "$launch" "$tmp/ready.yaml" --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err" & launcher=$!
  wait_for_line "started follower" 30 || fail "follower not started after the ready file appeared"
  gap=$(awk -v a="$(time_of "started maker")" -v b="$(time_of "started follower")" "BEGIN {print (b - a + 86400) % 86400}")
  awk -v g="$gap" "BEGIN {exit !(g >= 0.55)}" || fail "follower started $gap s after maker, before its file"
  grep -q "started maker .*touch $tmp/logs/[0-9TZ-]*/made;" "$tmp/launch.err" || fail "\${run_dir} not expanded"
  kill -TERM $launcher; wait $launcher || fail "ready profile: exit $? after SIGTERM"
  sed -i "s/sleep 0.6; touch/sleep 600; touch/; s/ready: \"file/ready_timeout_s: 1\n    ready: \"file/" "$tmp/ready.yaml"
  timeout 20 "$launch" "$tmp/ready.yaml" --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 1 ] && grep -q "maker not ready after 1.0 s (no file $tmp/logs/.*/made): stopping the profile" "$tmp/launch.err" &&
    ! grep -q "started follower" "$tmp/launch.err" || fail "readiness timeout: exit $code"
  echo "ok: a ready file holds the next process back (${gap} s), and a timeout stops the profile"

  # @file: of a symbolic link (ardop-sim --pty-link makes one) gives the link
  # target, like a file holding the path (ardop-board-sim --pty-link).
  cat >"$tmp/link.yaml" <<"PROFILE"
record: false
processes:
  - name: linker
    binary: /bin/sh
    args: [-c, "ln -s /dev/null ${run_dir}/port.link; echo /dev/zero >${run_dir}/port.file; exec sleep 600"]
    ready: "file:${run_dir}/port.file"
  - name: user
    binary: /bin/sleep
    args: ["600", "@file:${run_dir}/port.link", "@file:${run_dir}/port.file"]
PROFILE
  "$launch" "$tmp/link.yaml" --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err" & launcher=$!
  wait_for_line "started user" 30 || fail "user not started after the link appeared"
  grep -q "started user .*: /bin/sleep 600 /dev/null /dev/zero" "$tmp/launch.err" ||
    fail "@file: of a link or a file not resolved to its path: $(grep "started user" "$tmp/launch.err")"
  kill -TERM $launcher; wait $launcher || fail "link profile: exit $? after SIGTERM"
  echo "ok: @file: gives a symbolic link target and a file first line"

  cat >"$tmp/missing.yaml" <<PROFILE
processes:
  - name: motion
    binary: ardop-motion
  - name: sim
    binary: ardop-no-such-sim
PROFILE
  "$launch" "$tmp/missing.yaml" --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 1 ] && grep -q "process sim needs ardop-no-such-sim, which is not built" "$tmp/launch.err" ||
    fail "missing binary: exit $code"
  grep -q "started" "$tmp/launch.err" && fail "something started although a binary was missing"
  sed -i "s/binary: ardop-no-such-sim/binary: ardop-no-such-sim\n    optional: true/" "$tmp/missing.yaml"
  "$launch" "$tmp/missing.yaml" --log-dir "$tmp/logs" --no-record >/dev/null 2>"$tmp/launch.err" & launcher=$!
  wait_for_line "started motion" 30
  kill -INT $launcher; wait $launcher
  grep -q "sim: ardop-no-such-sim is not built .*optional, skipped" "$tmp/launch.err" &&
    grep -q "started motion" "$tmp/launch.err" || fail "an optional missing binary was not skipped"
  echo "ok: a missing binary is named and nothing starts; an optional one is skipped"

  # Until two status prints show motion running (its heartbeat seen, so idle,
  # next in the profile, would have been started by then if it were selected).
  "$launch" "$tmp/supervised.yaml" --only ardop-motion --no-record --log-dir "$tmp/logs" \
    --status-period 0.3 >"$tmp/status.out" 2>"$tmp/launch.err" & launcher=$!
  for _ in $(seq 300); do
    [ "$(grep -c "motion *running .*heartbeat" "$tmp/status.out")" -ge 2 ] && break
    sleep 0.1
  done
  kill -INT $launcher; wait $launcher
  [ "$(grep -c "motion *running .*heartbeat" "$tmp/status.out")" -ge 2 ] ||
    fail "--only ardop-motion: motion not seen running: $(tail -3 "$tmp/status.out")"
  grep -q "started motion" "$tmp/launch.err" && ! grep -q "started idle" "$tmp/launch.err" ||
    fail "--only ardop-motion started the wrong processes"
  "$launch" "$tmp/supervised.yaml" --only motion,nosuch >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 2 ] && grep -q "\-\-only nosuch: profile supervised has no such process (it has: motion (ardop-motion), idle (/bin/sleep))" "$tmp/launch.err" ||
    fail "--only with an unknown name: exit $code"
  echo "ok: --only starts the named processes and refuses unknown names"

  "$launch" no_such_profile >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 2 ] && grep -q "no profile no_such_profile .*profiles in .*: .*motion .*robot .*sim" "$tmp/launch.err" ||
    fail "unknown profile: exit $code"
  bash "$source_dir/tools/launch.sh" >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 2 ] && grep -q "^usage: tools/launch.sh PROFILE" "$tmp/launch.err" && ! grep -q "line [0-9]" "$tmp/launch.err" ||
    fail "launch.sh without arguments: exit $code"
  bash "$source_dir/tools/launch.sh" motion /nonexistent >/dev/null 2>"$tmp/launch.err"; code=$?
  [ $code -eq 2 ] && grep -q "build directory /nonexistent does not exist" "$tmp/launch.err" ||
    fail "launch.sh with a wrong build directory: exit $code"
  echo "ok: unknown profiles and wrong launch.sh arguments are explained"

  # The board profile: the real firmware under simavr, the controller on its pty.
  if [ -x "$build/bin/ardop-board-sim" ] && [ -x "$build/bin/ardop-controller" ] && [ -f "$build/firmware/ardop_firmware.elf" ]; then
    "$launch" board --no-record --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err" & launcher=$!
    "$probe" heartbeat ardop-controller --timeout 60 >/dev/null 2>&1 || fail "board profile: no controller heartbeat"
    grep -q "started controller (pid [0-9]*), log .*: [^ ]*/ardop-controller --port /dev/pts/[0-9]* --no-realtime$" "$tmp/launch.err" ||
      fail "the controller did not get the pty path from the board"
    kill -KILL "$(pid_of controller)"
    wait_for_line "controller killed by signal 9 (SIGKILL) .* left down (policy manual). Start it by hand: .*/ardop-controller --port /dev/pts/" 30 ||
      fail "the controller was not left down for an operator"
    kill -TERM $launcher; wait $launcher; code=$?
    [ $code -eq 0 ] || fail "board profile: exit $code after SIGTERM"
    grep -q "stopped board (pid [0-9]*): exited with status 0" "$tmp/launch.err" || fail "board not stopped cleanly"
    echo "ok: the board profile hands the pty to the controller; a dead controller stays down"
  else
    echo "skip: board profile (ardop-board-sim, ardop-controller or the firmware not built)"
  fi

  url="udpm://239.255.76.67:7669?ttl=0"
  "$launch" motion --lcm-url "$url" --no-record --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err" & launcher=$!
  "$probe" heartbeat ardop-motion --lcm-url "$url" --timeout 30 >/dev/null 2>&1 ||
    fail "the launcher did not hand --lcm-url to ardop-motion"
  kill -TERM $launcher; wait $launcher
  echo "ok: the children use the launcher'"'"'s --lcm-url"

  bash "$source_dir/tools/launch.sh" motion "$build" --log-dir "$tmp/logs" >/dev/null 2>"$tmp/launch.err" & launcher=$!
  "$probe" heartbeat ardop-motion --timeout 30 >/dev/null 2>&1 || fail "tools/launch.sh motion: no heartbeat"
  kill -TERM $launcher; wait $launcher; code=$?
  [ $code -eq 0 ] || fail "tools/launch.sh motion: exit $code after SIGTERM"
  echo "ok: tools/launch.sh motion runs the motion profile"' launch "$source_dir" "$build" "$tmp"
