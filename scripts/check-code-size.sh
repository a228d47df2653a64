#!/usr/bin/env bash
# The size rules of the kernel and the recording sources (issue 25, docs/architecture.md):
#   - no function in core/ or sources/ longer than 100 lines (definition to closing brace);
#   - no file in core/src longer than 500 lines.
# A long function does several jobs; split it into named steps.  Functions are found by Universal
# Ctags (Debian's universal-ctags), which gives each definition's first and last line.
# Usage: scripts/check-code-size.sh [--max-function N] [--max-file N] [--file-dir D] [DIR ...]
#   DIR: where functions are measured (default: core sources); D: whose .cpp files are measured
#   (default: core/src).  Exit 1 on a breach, 2 on a usage error.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
max_function=100
max_file=500
file_dir=core/src
dirs=()
while [ $# -gt 0 ]; do
  case "$1" in
    --max-function) max_function="$2"; shift 2 ;;
    --max-file) max_file="$2"; shift 2 ;;
    --file-dir) file_dir="$2"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "check-code-size: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) dirs+=("$1"); shift ;;
  esac
done
[ ${#dirs[@]} -gt 0 ] || dirs=(core sources)
if ! ctags --version 2>/dev/null | grep -q "Universal Ctags"; then
  echo "check-code-size: needs Universal Ctags (apt-get install universal-ctags; scripts/install-deps.sh installs it)" >&2
  exit 2
fi
cd "$here"
failed=0
# One line per function definition: "<last line> <first line> <file> <name>".
while read -r end start file name; do
  len=$(( end - start + 1 ))
  if [ "$len" -gt "$max_function" ]; then
    echo "$file:$start: function '$name' is $len lines long (at most $max_function)"
    failed=1
  fi
done < <(ctags -x --_xformat="%{end} %n %F %N" --kinds-C++=f --fields=+ne --language-force=C++ -R \
           --langmap=C++:+.hpp "${dirs[@]}" 2>/dev/null)
for f in "$file_dir"/*.cpp; do
  [ -e "$f" ] || continue
  n=$(wc -l < "$f")
  if [ "$n" -gt "$max_file" ]; then
    echo "$f: $n lines (a file in $file_dir has at most $max_file)"
    failed=1
  fi
done
if [ "$failed" -eq 0 ]; then
  echo "check-code-size: every function in ${dirs[*]} is at most $max_function lines, every $file_dir file at most $max_file"
fi
exit "$failed"
