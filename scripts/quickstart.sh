#!/usr/bin/env bash
# Installs, builds and runs the main job on a small default: writes a demo dataset under
# data/demo and prints its summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build/tools/shards demo --out data/demo --force
build/tools/shards verify data/demo
