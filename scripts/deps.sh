#!/usr/bin/env bash
# Installs the Debian packages ratem needs to build and test, only when one
# is missing: apt-get update, then apt-get install (with sudo when not root).
set -euo pipefail

packages=(
  cmake make g++ pkg-config gnuplot-nox clang-format
  libeigen3-dev libboost-dev libprotobuf-dev protobuf-compiler libspdlog-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev libsodium-dev
  libtomlplusplus-dev nlohmann-json3-dev libnanoflann-dev graphviz
  systemd iproute2 nftables
  clang libclang-rt-14-dev
  liblcm-dev
  ccache
  # The Python client (scripts/python): protobuf for its Envelopes, PyNaCl
  # (libsodium) for its sessions with keyed daemons (ratem_session.py).
  python3-protobuf python3-nacl
  # ROS 1 at Debian's Noetic level: ratem-ros, --rosbag and their tests (the
  # build skips them without; gencpp generates ratem-ros's message).
  libroscpp-dev librosbag-storage-dev libsensor-msgs-dev libvisualization-msgs-dev
  libtf2-ros-dev libstd-msgs-dev libgeometry-msgs-dev ros-core-dev
  python3-gencpp python3-genmsg python3-genpy python3-rosbag python3-rosmaster python3-rospy
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  sudo="sudo"
fi
echo "deps: installing ${missing[*]}" >&2
$sudo apt-get update
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y --no-install-recommends "${missing[@]}"
