#!/usr/bin/env bash
# The checker itself: a 100-line function and a 500-line file pass, a 101-line function and a
# 501-line file are named with their length, and the exit status says which.
set -euo pipefail
checker="$1"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/ok" "$work/long" "$work/files"
body() {  # body N: a function definition of exactly N lines
  echo "int f$1(int x) {"
  for ((i = 0; i < $1 - 2; ++i)); do echo "  x += $i;"; done
  echo "}"
}
body 100 > "$work/ok/a.cpp"
body 101 > "$work/long/b.cpp"
for ((i = 0; i < 500; ++i)); do echo "// $i"; done > "$work/files/fits.cpp"
"$checker" --file-dir "$work/files" "$work/ok" > "$work/out" || { cat "$work/out"; echo "FAIL: a 100-line function was refused"; exit 1; }
rc=0
"$checker" --file-dir "$work/files" "$work/long" > "$work/out" || rc=$?
grep -q "b.cpp:1: function 'f101' is 101 lines long (at most 100)" "$work/out" || { cat "$work/out"; echo "FAIL: the 101-line function was not named"; exit 1; }
[ "$rc" -eq 1 ] || { echo "FAIL: exit $rc for a long function, expected 1"; exit 1; }
echo "// one more" >> "$work/files/fits.cpp"
rc=0
"$checker" --file-dir "$work/files" "$work/ok" > "$work/out" || rc=$?
grep -q "fits.cpp: 501 lines" "$work/out" || { cat "$work/out"; echo "FAIL: the 501-line file was not named"; exit 1; }
[ "$rc" -eq 1 ] || { echo "FAIL: exit $rc for a long file, expected 1"; exit 1; }
rc=0
"$checker" --no-such-option > /dev/null 2>&1 || rc=$?
[ "$rc" -eq 2 ] || { echo "FAIL: exit $rc for a usage error, expected 2"; exit 1; }
echo "check-code-size self-test: ok"
