#!/usr/bin/env bash
# Installs what gls needs to build and test on Debian 12 (run as root, or with sudo).
set -euo pipefail
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake pkg-config \
  libeigen3-dev libomp-dev libsuitesparse-dev zlib1g-dev \
  libpcl-dev libflann-dev libopenvdb-dev libtbb-dev openmpi-bin libopenmpi-dev \
  libgtest-dev clang-tidy clang-format nlohmann-json3-dev \
  pybind11-dev python3-dev python3-numpy python3-pytest python3-open3d libopenmesh-dev >/dev/null
