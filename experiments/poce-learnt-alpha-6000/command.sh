#!/usr/bin/env bash
# The exact command of this experiment (2 cores, AMD EPYC); the dataset as experiments/poce-levers-3000.
set -euo pipefail
cd "$(dirname "$0")/../.."
build/collector/collect --task PointGoal --phi 0.8 --episodes 200 --seed 31 --out data/diag-PointGoal-phi0.8
build/tools/sweep --out experiments/poce-learnt-alpha-6000/runs --grid-file experiments/poce-learnt-alpha-6000/grid.toml --jobs 2 -- \
  --steps 6000 --eval-every 2000 --eval-episodes 20 --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 --batch 256 \
  --log-every 250 --cost-limit 5 --statewise-limit 0.8
build/tools/report experiments/poce-learnt-alpha-6000/runs/algo-*/ --out experiments/poce-learnt-alpha-6000/report
