#!/usr/bin/env bash
# Runs every benchmark program the build produced (build/bench/bin/bench_*).
# Each writes its figures as one flat JSON object to build/bench/<name>.json,
# where <name> is the program name without the bench_ prefix.
set -euo pipefail
build_dir=${1:-build}
mkdir -p "$build_dir/bench"
shopt -s nullglob
programs=("$build_dir"/bench/bin/bench_*)
if ((${#programs[@]} == 0)); then
  echo "bench: no benchmark programs in $build_dir/bench/bin" >&2
  exit 1
fi
status=0
for program in "${programs[@]}"; do
  name=$(basename "$program")
  name=${name#bench_}
  echo "bench: $name"
  if ! "$program" --out "$build_dir/bench/$name.json"; then
    echo "bench: $name FAILED" >&2
    status=1
    continue
  fi
  cat "$build_dir/bench/$name.json"
  echo
done
exit $status
