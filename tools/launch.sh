#!/usr/bin/env bash
# Compatibility wrapper: runs build/bin/ardop-launch (the supervising
# launcher, tools/launch/) with the same profile.
#
#   tools/launch.sh PROFILE [BUILD_DIR] [ardop-launch options...]
set -uo pipefail
source_dir=$(cd "$(dirname "$0")/.." && pwd)
if (($# == 0)); then
  echo "usage: tools/launch.sh PROFILE [BUILD_DIR] [options]   (profiles: $(cd "$source_dir/config/launch" && ls *.yaml 2>/dev/null | sed 's/\.yaml$//' | tr '\n' ' '))" >&2
  exit 2
fi
profile=$1
shift
build_dir=$source_dir/build
if (($# > 0)) && [[ $1 != -* ]]; then build_dir=$1; shift; fi
if [ ! -d "$build_dir" ]; then
  echo "launch.sh: build directory $build_dir does not exist (build first: make build)" >&2
  exit 2
fi
launcher=$(cd "$build_dir" && pwd)/bin/ardop-launch
if [ ! -x "$launcher" ]; then
  echo "launch.sh: $launcher is not built (cmake --build $build_dir --target ardop-launch)" >&2
  exit 2
fi
exec "$launcher" "$profile" "$@"
