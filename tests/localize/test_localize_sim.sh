#!/usr/bin/env bash
# ardop-localize end to end: --sim --fast starts ardop-sim (localization
# scene, noise model on), ardop-controller and ardop-vision in lock-step on an
# isolated bus, moves and turns the strip 3 times and measures it. The run must
# pass (every trial within the paper's 0.4 cm), print one line per trial and end
# with exactly `localize: 3 trials, max error X cm`; a tolerance no
# measurement can meet must make it fail with a non-zero exit.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

set +e
"$build/bin/ardop-localize" --sim --fast --trials 3 --frames 3 --run-dir "$tmp/run" >"$tmp/out" 2>"$tmp/err"
code=$?
set -e
cat "$tmp/out"
[ $code -eq 0 ] || fail "ardop-localize exits $code: $(tail -5 "$tmp/err")"
[ "$(grep -c '^trial [0-9]*: .* ok$' "$tmp/out")" -eq 3 ] || fail "not 3 trials ok"
tail -1 "$tmp/out" | grep -Eq '^localize: 3 trials, max error [0-9]+\.[0-9]+ cm$' ||
  fail "last line: $(tail -1 "$tmp/out")"

# An impossible tolerance (0.001 mm): the same run must fail.
set +e
"$build/bin/ardop-localize" --sim --fast --trials 1 --frames 1 --tolerance 0.0001 \
  --run-dir "$tmp/run2" >"$tmp/out2" 2>"$tmp/err2"
code=$?
set -e
cat "$tmp/out2"
[ $code -eq 1 ] || fail "an impossible tolerance exits $code"
grep -q 'FAIL$' "$tmp/out2" || fail "no failed trial reported"
tail -1 "$tmp/out2" | grep -Eq '^localize: 1 trials, max error [0-9]+\.[0-9]+ cm$' ||
  fail "last line: $(tail -1 "$tmp/out2")"
((failures == 0)) || exit 1
echo "ok: ardop-localize in lock-step"
