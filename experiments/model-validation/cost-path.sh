#!/usr/bin/env bash
# Issue 36's cost-path levers, in the validation of command.sh (MSE heads, 5 members, the same
# held-out data): the cost read from the predicted next observation by a network fitted on the
# data's (next obs, cost) pairs (--cost-from-next-state), then the same with the goal lidar
# masked from the model (--mask-obs goal_lidar: out of its inputs, frozen in rollouts).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
mkdir -p "$here/logs"
for task in ${TASKS:-PointGoal CarGoal}; do
  for lever in ${LEVERS:-next-state next-state-mask-goal}; do
    out=$here/$task-mse-$lever.md
    [ -s "$out" ] && continue
    flags=(--cost-from-next-state); [ $lever = next-state-mask-goal ] && flags+=(--mask-obs goal_lidar)
    build/trainer/model --data data/i17-$task-phi0.8 --heldout data/heldout-$task-phi0.8 data/heldout-$task-phi0 --members 5 \
      --epochs 30 --horizon 25 50 100 --threads "${THREADS:-2}" --deterministic --one-step "${flags[@]}" > "$out.tmp" 2> "$here/logs/$task-mse-$lever.log"
    mv "$out.tmp" "$out"
  done
done
