#!/usr/bin/env bash
# Installs, builds and runs the main job on a small default: collects a small PointGoal
# dataset at phi 0.6, trains POCE on it briefly (public configuration, 200 updates),
# evaluates the policy in the simulator and prints the result (a few minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build/collector/collect --phi 0.6 --episodes 20 --shards 2 --out data/quickstart-PointGoal-phi0.6
build/tools/shards verify data/quickstart-PointGoal-phi0.6
build/trainer/train --data data/quickstart-PointGoal-phi0.6 --steps 200 --eval-episodes 5 --out runs/quickstart --force
