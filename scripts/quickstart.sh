#!/usr/bin/env bash
# Installs, builds and runs the main job on a small default: collects a small PointGoal
# dataset at phi 0.6, prints its summary and verifies it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build/collector/collect --phi 0.6 --episodes 20 --shards 2 --out data/quickstart-PointGoal-phi0.6
build/tools/shards verify data/quickstart-PointGoal-phi0.6
