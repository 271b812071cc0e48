#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine: install what is needed, build, then
#   scripts/quickstart.sh demo   run the main job (simulated teach + repeat; no robot, no camera needed)
#   scripts/quickstart.sh test   run the whole test suite
#   scripts/quickstart.sh build  only install and build
# Environment: BUILD_DIR (default build), JOBS (default: number of cores), SKIP_INSTALL=1 to skip apt-get.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
what="${1:-demo}"
build_dir="${BUILD_DIR:-build}"
jobs="${JOBS:-$(nproc)}"

packages=(
  build-essential cmake ninja-build pkg-config ccache git
  libopencv-dev libtbb-dev libyaml-cpp-dev libeigen3-dev libzstd-dev
  libcli11-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev       # the libFuzzer target for the graph loader
  xvfb xauth                     # the ground-truth tool's window test runs under a virtual X server
  time                           # /usr/bin/time: peak memory in scripts/bench-offline.sh
  ros-core python3-rostopic python3-rosbag libroscpp-dev librosbag-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev libstd-msgs-dev pluginlib-dev  # plugins/ros (ROS 1): roscore, rosbag record and the headers; pluginlib-dev for rosbag/bag.h
  libavformat-dev libavcodec-dev libswscale-dev libjpeg-dev  # videos read in place of records (plugins/record/lib/src/video.cpp)
  libpng-dev                     # plot_core writes PNGs itself (OpenCV imgcodecs loads ~80 libraries)
  libexpat1-dev                  # plot_core_tests parse the SVG figures they check
  libdeflate-dev                 # record frames' CRC-32, several times faster than zlib's
)

install_packages() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "quickstart: all ${#packages[@]} packages already installed"
    return
  fi
  echo "quickstart: installing ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# The arm64 cross build and its tests under qemu (scripts/arm64-test.sh): the :arm64 libraries come through
# multiarch, which apt is told about once. Installed apart from the rest, and not fatal: where multiarch cannot
# be satisfied (a mirror without arm64, held packages) everything else still builds, and the arm64 test skips
# with the names of what is missing.
arm64_packages=(g++-aarch64-linux-gnu qemu-user libopencv-core-dev:arm64 libopencv-imgproc-dev:arm64 libtbb-dev:arm64 libgtest-dev:arm64)

install_arm64_packages() {
  local missing=()
  for p in "${arm64_packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return
  echo "quickstart: installing the arm64 cross packages ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then $sudo dpkg --add-architecture arm64; fi
  if ! { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"; }; then
    echo "quickstart: WARNING: the arm64 cross packages could not be installed; the arm64 tests will be skipped" >&2
  fi
}

build() {
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release
  cmake --build "$build_dir" -j "$jobs"
}

# What failed, and the lines of each failed test's output that say why (failures, sanitizer reports, the
# sanitizer pass's own steps), from ctest's LastTest.log.
failure_digest() {
  local dir="$1/Testing/Temporary"
  [ -f "$dir/LastTestsFailed.log" ] || return 0
  echo "==== failure digest ===="
  while IFS=: read -r _ name; do
    echo "---- $name"
    awk -v t="$name" '$0 ~ "^[0-9]+/[0-9]+ Testing: " t "$" {on = 1; next} on && /^[0-9]+\/[0-9]+ Testing: / {on = 0} on' \
      "$dir/LastTest.log" | grep -E "FAILED|Failed|\*\*\*|Failure|ERROR|Sanitizer|SUMMARY|sanitize:|Expected|Which is|error:|Timeout" | tail -40
  done < "$dir/LastTestsFailed.log"
}

[ "${SKIP_INSTALL:-0}" = 1 ] || { install_packages; install_arm64_packages; }
build

case "$what" in
  build) ;;
  demo) exec "$here/scripts/main-job.sh" "$build_dir" ;;
  test)
    # The ground-truth tool's window test needs an X server: start a virtual one when there is none.
    if [ -z "${DISPLAY:-}" ] && command -v Xvfb > /dev/null; then
      Xvfb :97 -screen 0 1280x1024x24 -nolisten tcp > /dev/null 2>&1 &
      xvfb_pid=$!
      trap 'kill $xvfb_pid 2> /dev/null || true' EXIT
      export DISPLAY=:97
      sleep 1
    fi
    # Tests that share work directories or measure timing run alone (RUN_SERIAL); the rest use both cores.
    # On a failure, a digest at the very end (a CI log that keeps only its head and tail still shows what failed).
    ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" --timeout 900 || { failure_digest "$build_dir"; exit 8; }
    ;;
  *) echo "usage: $0 [demo|test|build]" >&2; exit 2 ;;
esac
