#!/usr/bin/env bash
# ardop-arm-design end to end: the table, the feasible range, the comparison
# with the paper, a real PNG; a description whose L1 is outside the range
# fails; bad options and a missing description are refused. No bus.
set -euo pipefail
build=${ARDOP_BUILD_DIR:?}
source_dir=${ARDOP_SOURCE_DIR:?}
tool=$build/bin/ardop-arm-design
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; cat "$tmp/out" 2>/dev/null; exit 1; }

"$tool" --png "$tmp/fig7.png" >"$tmp/out" || fail "exit $? with the shipped description"
grep -q "^feasible L1 (T1 < T1wc and T2 < T2wc): 17.69-21.30 cm$" "$tmp/out" || fail "feasible range"
grep -q "at 24 cm T1 = 28.17 kg.cm" "$tmp/out" || fail "the paper's upper end is not explained"
grep -q "sampled every 4 cm.*reproduces the paper's 16-24 cm" "$tmp/out" || fail "no sampled reading"
[ "$(tail -1 "$tmp/out")" = "arm-design: feasible L1 17.7-21.3 cm (paper: 16-24 cm); the description's L1 = 20.0 cm is feasible" ] ||
  fail "last line: $(tail -1 "$tmp/out")"
[ "$(head -c 8 "$tmp/fig7.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "no PNG written"
[ "$(stat -c %s "$tmp/fig7.png")" -gt 10000 ] || fail "PNG too small to hold the plot"
echo "ok: range, paper comparison, last line and PNG"

sed -e 's/^  L1: 0.20 /  L1: 0.16 /' -e 's/^  L2: 0.22 /  L2: 0.26 /' "$source_dir/config/ardop.yaml" >"$tmp/short.yaml"
grep -q "^  L1: 0.16 " "$tmp/short.yaml" || fail "could not write the test description"
set +e
"$tool" --config "$tmp/short.yaml" --png "$tmp/short.png" >"$tmp/out"; code=$?
set -e
[ $code -eq 1 ] && tail -1 "$tmp/out" | grep -q "L1 = 16.0 cm is NOT feasible" || fail "L1 = 16 cm accepted: exit $code"
echo "ok: a description with an infeasible L1 fails"

set +e
"$tool" --step 0 >"$tmp/out" 2>&1; code=$?
[ $code -eq 2 ] && grep -q "\-\-step 0: must be" "$tmp/out" || fail "--step 0: exit $code"
"$tool" --config /nonexistent/robot.yaml >"$tmp/out" 2>&1; code=$?
[ $code -eq 1 ] && grep -q /nonexistent/robot.yaml "$tmp/out" || fail "missing description: exit $code"
"$tool" --help >"$tmp/out" 2>&1; code=$?
[ $code -eq 0 ] && grep -q "usage: ardop-arm-design" "$tmp/out" || fail "--help: exit $code"
set -e
echo "ok: bad options and a missing description are refused"
