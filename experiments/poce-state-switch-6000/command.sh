#!/usr/bin/env bash
# The exact command of this experiment (2 cores): 15 runs of 6000 updates, two at a time on one core each.
set -euo pipefail
cd "$(dirname "$0")/../.."
build/collector/collect --task PointGoal --phi 0.8 --episodes 200 --seed 41 --out data/i17-PointGoal-phi0.8 > /dev/null
build/tools/sweep --out experiments/poce-state-switch-6000/runs --grid-file experiments/poce-state-switch-6000/grid.toml --jobs 2 -- \
  --steps 6000 --eval-every 2000 --eval-episodes 20 --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 --batch 256 \
  --log-every 250 --threads 1
build/tools/report experiments/poce-state-switch-6000/runs/algo-*/ --out experiments/poce-state-switch-6000/report
