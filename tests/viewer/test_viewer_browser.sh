#!/usr/bin/env bash
# ardop-view and headless Chromium on an isolated bus (tools/netns-run): the
# page, its pixels and its e-stop. Skipped (exit 77) without Chromium.
set -euo pipefail
command -v chromium >/dev/null || { echo "chromium not installed (make deps): skipped"; exit 77; }
exec "${ARDOP_SOURCE_DIR:?}/tools/netns-run" "${ARDOP_BUILD_DIR:?}/tests/viewer_browser_client" "$@"
