#!/usr/bin/env bash
# ardop-motion refuses planning options that would weaken or switch off planning
# (issue 7, item 4): a time budget of 0 or below, a negative or NaN margin. Each
# exits 2 at once with one line naming the option and what it accepts, before
# the process touches the bus; sane values are still accepted (--help).
set -euo pipefail
motion=${ARDOP_BUILD_DIR:?}/bin/ardop-motion
fail=0
for args in "--time-budget -1" "--time-budget 0" "--time-budget nan" "--margin nan" \
            "--margin -5" "--margin=inf"; do
  set +e
  err=$(timeout 10 "$motion" $args 2>&1 >/dev/null)
  code=$?
  set -e
  option=${args%% *}; option=${option%%=*}
  if [ $code -ne 2 ]; then echo "FAIL: ardop-motion $args exited $code, expected 2"; fail=1; fi
  if ! grep -q -- "bad value .* for $option: expected a number" <<<"$err"; then
    echo "FAIL: ardop-motion $args: unclear error: $err"; fail=1
  fi
done
"$motion" --time-budget 0.2 --margin 0 --help >/dev/null || { echo "FAIL: good values refused"; fail=1; }
[ $fail -eq 0 ] && echo "ok: bad planning options refused"
exit $fail
