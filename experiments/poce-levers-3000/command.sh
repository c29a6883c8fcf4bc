#!/usr/bin/env bash
# The exact command of this experiment (2 cores, AMD EPYC); the dataset first.
set -euo pipefail
cd "$(dirname "$0")/../.."
build/collector/collect --task PointGoal --phi 0.8 --episodes 200 --seed 31 --out data/diag-PointGoal-phi0.8
build/tools/sweep --out experiments/poce-levers-3000/runs --grid-file experiments/poce-levers-3000/grid.toml --jobs 2 -- \
  --steps 3000 --eval-every 1000 --eval-episodes 20 --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 --batch 256 \
  --log-every 250 --cost-limit 5 --statewise-limit 0.8
build/tools/report experiments/poce-levers-3000/runs/algo-*/ --out experiments/poce-levers-3000/report
