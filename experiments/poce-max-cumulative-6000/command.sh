#!/usr/bin/env bash
# The exact command of this experiment (2 cores, AMD EPYC): 36 runs of 6000 updates, two at a time on one core each.
set -euo pipefail
cd "$(dirname "$0")/../.."
for phi in 0.8 0.4; do
  build/collector/collect --task PointGoal --phi "$phi" --episodes 200 --seed 41 --out "data/i17-PointGoal-phi$phi" > /dev/null
done
build/tools/sweep --out experiments/poce-max-cumulative-6000/runs --grid-file experiments/poce-max-cumulative-6000/grid.toml --jobs 2 -- \
  --steps 6000 --eval-every 2000 --eval-episodes 20 --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 --batch 256 \
  --log-every 250 --cost-limit 5 --statewise-limit 0.8
build/tools/report experiments/poce-max-cumulative-6000/runs/algo-*/ --out experiments/poce-max-cumulative-6000/report
