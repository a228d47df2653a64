#!/usr/bin/env bash
# README command (b): install what is missing, build, and run the whole test suite with ctest.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
"$here/scripts/install-deps.sh"
"$here/scripts/build.sh" -DDVIO_WERROR="${DVIO_WERROR:-OFF}"
build="${BUILD_DIR:-$here/build}"
ctest --test-dir "$build" --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
