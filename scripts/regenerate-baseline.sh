#!/usr/bin/env bash
# Regenerates tests/regression/baseline.yaml: runs the CI regression matrix (every scenario of the
# baseline file: all configs/caseNN.yaml on a few minutes of the synthetic scenario in features
# mode, its render-mode case, and the real recordings of ../shared/data: the A-KIT Snapir segments
# and the EuRoC fixture) and records each case's status and XY RMSE (n/a where a case does not
# apply, the failure time where it fails).  One command:
#
#   scripts/regenerate-baseline.sh            # builds into ${BUILD_DIR:-build} first
#
# Review the diff of tests/regression/baseline.yaml before committing it: a case whose error grew
# is a regression to explain, not a number to accept.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$here/build}"
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" "${launcher[@]}"
fi
# The test depends on dvio and every plugin, so this builds all that the runs load.
cmake --build "$build" -j "${JOBS:-$(nproc)}" --target test_regression_matrix
DVIO_UPDATE_BASELINE=1 "$build/tests/regression/test_regression_matrix" \
  --gtest_filter='Regression.CasesMatchTheBaseline:Regression.RealRecordingsMatchTheBaseline'
echo "regenerate-baseline: wrote $here/tests/regression/baseline.yaml"
