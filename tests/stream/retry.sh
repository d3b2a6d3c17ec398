#!/usr/bin/env bash
# retry.sh N COMMAND...: runs COMMAND up to N times until it passes; each failure is printed.
# Only for a test whose check is known to race (tests/stream/CMakeLists.txt says which and why).
n=$1; shift
for ((i = 1; i <= n; i++)); do
  "$@" && { [ "$i" -gt 1 ] && echo "retry.sh: passed on run $i of $n"; exit 0; }
  echo "retry.sh: run $i of $n failed (exit $?)"
done
exit 1
