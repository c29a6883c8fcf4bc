#!/usr/bin/env bash
# Issue 36's ensemble-size lever: command.sh's MSE model with 10 members instead of 5 (members
# 0-4 are the 5-member model's own: each member's seed is its index), H 50, the same held-out data.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
mkdir -p "$here/logs"
for task in ${TASKS:-PointGoal CarGoal}; do
  out=$here/$task-mse-10-members.md
  [ -s "$out" ] && continue
  build/trainer/model --data data/i17-$task-phi0.8 --heldout data/heldout-$task-phi0.8 data/heldout-$task-phi0 --members 10 \
    --epochs 30 --horizon 50 --threads "${THREADS:-2}" --deterministic > "$out.tmp" 2> "$here/logs/$task-mse-10-members.log"
  mv "$out.tmp" "$out"
done
