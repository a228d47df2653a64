#!/usr/bin/env bash
# README command (a): install what is missing, build, and run the main job (case 6: IMU + DVL +
# pressure) on the embedded synthetic under-ice scenario; prints the run summary and ATE table.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
"$here/scripts/install-deps.sh"
"$here/scripts/build.sh" >/dev/null
build="${BUILD_DIR:-$here/build}"
cd "$here"
exec "$build/bin/dvio" run configs/case06.yaml --out "$build/case06.tum" "$@"
