#!/usr/bin/env bash
# Installs the Debian packages a tier needs, plus any named after it; does nothing when they are
# all present. Usage: install-deps.sh [main|test|bench] [PACKAGE...]. One list, three tiers:
#   main   building the binaries and the Python module, and running them (the quickstart);
#   test   main's, and what the tests need on top: GoogleTest, the Python readers' optional
#          modules, the report's SVG converter, a local Slurm cluster, clang's libFuzzer;
#   bench  test's, and the side-by-side benchmarks' peer: PyTorch with an optimised BLAS.
set -euo pipefail
tier=main
case "${1:-}" in main|test|bench) tier=$1; shift ;; esac
main=(
  cmake g++ make pkg-config
  libbullet-dev libeigen3-dev libprotobuf-dev protobuf-compiler libcli11-dev libdnnl-dev
  libhdf5-dev libzip-dev libssl-dev zlib1g-dev
  python3 python3-protobuf python3-numpy python3-dev pybind11-dev python3-pybind11
)
test=(
  libgtest-dev libgmock-dev git
  python3-crc32c python3-h5py python3-venv python3-wheel librsvg2-bin
  slurm-wlm munge
  clang libclang-rt-14-dev
)
bench=(python3-torch libopenblas0-pthread)
packages=("$@" "${main[@]}")
[ "$tier" = main ] || packages+=("${test[@]}")
[ "$tier" = bench ] && packages+=("${bench[@]}")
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
