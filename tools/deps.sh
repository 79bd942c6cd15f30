#!/usr/bin/env bash
# Installs every Debian 12 package the ARDOP stack needs to build, test and run
# in simulation. Only apt-get is used; nothing else is downloaded. Packages
# already present are skipped, so `make deps` is cheap on a provisioned machine.
set -euo pipefail

packages=(
  # build
  build-essential cmake ninja-build pkg-config clang clang-format ccache
  # the fuzzer's sanitizer and libFuzzer runtimes (clang only recommends them)
  libclang-rt-14-dev
  # message bus (pkg-config lcm needs glib's headers, not pulled in by liblcm-dev)
  liblcm-dev liblcm-bin liblcm-java libglib2.0-dev
  # lcm-spy GUI and its plots, and a headless X for testing it
  default-jdk-headless default-jre libjchart2d-java xvfb xauth
  # core libraries
  libeigen3-dev libyaml-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev
  # motion planning, mapping, physics, vision, serial
  libompl-dev liboctomap-dev libode-dev libopencv-dev libserialport-dev
  # the real Kinect v1 (ardop-kinect)
  libfreenect-dev
  # benchmark-only: KDL for the IK comparison
  liborocos-kdl-dev
  # firmware toolchain and simulator (pkg-config simavr needs libelf-dev)
  gcc-avr avr-libc binutils-avr avrdude simavr libsimavr-dev libsimavrparts1 libelf-dev
  # ardop-view: JSON, three.js for the page (served locally), headless Chromium for its tests
  nlohmann-json3-dev libjs-three chromium
  # isolated test bus
  iproute2 util-linux procps
  # profiling (instruction counts are reliable on a busy machine: docs/performance.md)
  valgrind
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
