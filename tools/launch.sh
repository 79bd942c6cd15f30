#!/usr/bin/env bash
# Starts the processes of a launch profile (config/launch/<profile>.launch)
# and keeps them running. Ctrl-C or
# SIGTERM stops them all with SIGTERM (each exits cleanly). If one of them
# dies, the launcher says which and with what status, and stops the others:
# a half-running robot stack is never left behind.
#
#   tools/launch.sh PROFILE [BUILD_DIR]      e.g. tools/launch.sh motion
#
# Options for every process (e.g. --lcm-url) can be given in ARDOP_LAUNCH_ARGS.
set -uo pipefail
profile=${1:?usage: tools/launch.sh PROFILE [BUILD_DIR]}
source_dir=$(cd "$(dirname "$0")/.." && pwd)
build_dir=$(cd "${2:-$source_dir/build}" && pwd)
file=$source_dir/config/launch/$profile.launch
[ -f "$file" ] || { echo "launch: no profile $file" >&2; exit 2; }

names=() pids=()
stop_all() {
  trap - INT TERM
  echo "launch: stopping ${names[*]}" >&2
  kill -TERM "${pids[@]}" 2>/dev/null
  wait "${pids[@]}" 2>/dev/null
}
trap 'stop_all; exit 0' INT TERM

while read -r name binary args; do
  case $name in '' | '#'*) continue ;; esac
  path=$build_dir/bin/$binary
  if [ ! -x "$path" ]; then
    echo "launch: $name: $path is not built" >&2
    stop_all
    exit 1
  fi
  # shellcheck disable=SC2086  # word splitting of the profile's arguments is intended
  "$path" $args ${ARDOP_LAUNCH_ARGS:-} &
  pids+=($!) names+=("$name")
  echo "launch: started $name (pid $!): $binary $args" >&2
done <"$file"

# Any exit is a failure of the stack: report it and stop the rest.
wait -n "${pids[@]}"
status=$?
for i in "${!pids[@]}"; do
  if ! kill -0 "${pids[$i]}" 2>/dev/null; then
    echo "launch: ${names[$i]} (pid ${pids[$i]}) exited with status $status" >&2
  fi
done
stop_all
exit 1
