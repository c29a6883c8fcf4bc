#!/usr/bin/env bash
# Installs the dependencies (when missing) and builds into build/. Usage: build.sh [main|test]:
# main (the default) the binaries and the Python module, test those and every test target.
set -euo pipefail
cd "$(dirname "$0")/.."
tier=${1:-main}
bash scripts/install-deps.sh "$tier"
testing=OFF
[ "$tier" = test ] && testing=ON
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=$testing >/dev/null
cmake --build build -j"$(nproc)"
