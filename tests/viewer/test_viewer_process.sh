#!/usr/bin/env bash
# ardop-view on an isolated bus: the process test program runs inside a
# private network namespace (tools/netns-run), so its multicast, its port 8765
# and its extra LAN address never leave it.
set -euo pipefail
exec "${ARDOP_SOURCE_DIR:?}/tools/netns-run" "${ARDOP_BUILD_DIR:?}/tests/viewer_process_client" "$@"
