#!/usr/bin/env bash
# The exact command of this experiment (2 cores): 18 + 9 runs of 6000 updates, two at a time on one core each.
set -euo pipefail
cd "$(dirname "$0")/../.."
for phi in 0.8 0.4; do
  build/collector/collect --task PointGoal --phi "$phi" --episodes 200 --seed 41 --out "data/i17-PointGoal-phi$phi" > /dev/null
done
budget=(--steps 6000 --eval-every 2000 --eval-episodes 20 --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 --batch 256
  --log-every 250 --threads 1)
build/tools/sweep --out experiments/poce-state-switch-6000/runs --grid-file experiments/poce-state-switch-6000/grid.toml --jobs 2 -- "${budget[@]}"
build/tools/sweep --out experiments/poce-state-switch-6000/runs-phi0.4 --grid-file experiments/poce-state-switch-6000/grid-phi0.4.toml --jobs 2 -- "${budget[@]}"
build/tools/report experiments/poce-state-switch-6000/runs/algo-*/ --out experiments/poce-state-switch-6000/report
build/tools/report experiments/poce-state-switch-6000/runs-phi0.4/algo-*/ --out experiments/poce-state-switch-6000/report-phi0.4
/usr/bin/python3 experiments/poce-state-switch-6000/table.py > experiments/poce-state-switch-6000/table.md
