#!/usr/bin/env bash
# The diagnostic behind the Goal tasks' miss: the MSE model's one-step fit on the held-out data,
# R^2 of each observation group's change, of the reward and of the cost (then its H 50 rows again).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
for task in PointGoal CarGoal; do
  build/trainer/model --data data/i17-$task-phi0.8 --heldout data/heldout-$task-phi0.8 data/heldout-$task-phi0 --members 5 \
    --epochs 30 --horizon 50 --threads 2 --deterministic --one-step > "$here/one-step-$task.md.tmp" 2> "$here/logs/one-step-$task.log"
  mv "$here/one-step-$task.md.tmp" "$here/one-step-$task.md"
done
