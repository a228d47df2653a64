#!/usr/bin/env bash
# Installs the Debian 12 packages dvio needs to build and test — only those that are missing.
set -euo pipefail
PKGS=(g++ cmake ninja-build pkg-config
      libeigen3-dev libopencv-dev libyaml-cpp-dev libboost-dev libboost-math-dev
      libfmt-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
      # the real single-node Slurm test of `dvio sweep --emit slurm` (tests/matrix)
      slurm-wlm munge
      # libFuzzer targets (fuzz/, run for a bounded time by .ci/run)
      clang-14 libfuzzer-14-dev libclang-rt-14-dev
      # recordings (sources/): ROS1 bags without ROS, Water Linked JSON logs
      # (bag_file.cpp reads bags itself: libbz2-dev and libroslz4-dev decompress their chunks)
      librosbag-storage-dev libroslz4-dev libbz2-dev libroscpp-core-dev libconsole-bridge-dev libboost-filesystem-dev
      pluginlib-dev libclass-loader-dev librcpputils-dev librcutils-dev libament-index-cpp-dev libtinyxml2-dev
      # JSON (Water Linked logs; reading saved evaluation results, eval/src/results_io.cpp)
      nlohmann-json3-dev
      # scripts/check-code-size.sh (the function-length rule of core/ and sources/, run by ctest)
      universal-ctags)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
