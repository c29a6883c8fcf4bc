#!/usr/bin/env bash
# Installs the Debian packages the project needs, plus any named as arguments; does nothing
# when they are all present.
set -euo pipefail
packages=("$@"

  cmake g++ make pkg-config git
  libbullet-dev libeigen3-dev libprotobuf-dev protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
  libhdf5-dev libzip-dev libssl-dev zlib1g-dev libdnnl-dev
  python3 python3-protobuf python3-numpy python3-crc32c python3-h5py librsvg2-bin
  python3-dev pybind11-dev python3-pybind11 python3-venv python3-wheel
  slurm-wlm munge
  clang libclang-rt-14-dev
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "installing: ${missing[*]}" >&2
sudo_cmd=""
[ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo_cmd apt-get update -qq
$sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
