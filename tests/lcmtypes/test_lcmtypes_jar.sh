#!/usr/bin/env bash
# The jar `make spy` puts on lcm-spy's class path holds a class for every
# type of the message catalogue (lcmtypes/*.lcm), so every channel decodes.
set -euo pipefail
src=${ARDOP_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
build=${ARDOP_BUILD_DIR:-$src/build}
jar_file=$build/ardop_lcmtypes.jar
[ -f "$jar_file" ] || { echo "FAIL: no $jar_file (build target ardop_lcmtypes_jar)"; exit 1; }

classes=$(jar tf "$jar_file")
missing=0
count=0
for lcm_file in "$src"/lcmtypes/*.lcm; do
  type=$(basename "$lcm_file" .lcm)
  count=$((count + 1))
  if ! grep -qx "ardop/$type.class" <<<"$classes"; then
    echo "FAIL: $jar_file has no ardop/$type.class"
    missing=$((missing + 1))
  fi
done
((count > 0)) || { echo "FAIL: no .lcm files in $src/lcmtypes"; exit 1; }
((missing == 0)) || exit 1
echo "PASS: $count catalogue types in $jar_file"
