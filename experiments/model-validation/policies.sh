#!/usr/bin/env bash
# Issue 36's validation on the real rollouts of trained policies: per task, the model of
# command.sh (MSE, 5 members, the same fit as --check model's; AntVelocity reads the check's own
# cached model) rolls each trained policy's mean action for 500 steps from the first states of
# the held-out episodes; policies.py sets each predicted episode cost beside the simulator's on 100
# unseen layouts (eval100-latest.json) and beside the policy's own cost critic. Policies: BC and
# BC-Safe retrained on the Goal datasets (policy-grid.toml), and every run of
# experiments/poce-online-check and experiments/poce-model-check on the task that kept its checkpoint.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
mkdir -p "$here/logs"
build/tools/sweep --out $here/policy-runs --grid-file $here/policy-grid.toml --jobs "${JOBS:-2}" -- \
  --steps 20000 --eval-every 5000 --eval-episodes 20 --eval-steps 500 --log-every 500 --threads 1 > /dev/null
for run in $here/policy-runs/*/; do
  [ -f "$run/run.json" ] || continue
  [ -f "$run/eval100-latest.json" ] || build/trainer/evaluate "$run" --which latest --episodes 100 --seeds 2000 --statewise-limit 0.8 \
    --json "$run/eval100-latest.json" > /dev/null
done
for task in ${TASKS:-PointGoal CarGoal AntVelocity}; do
  out=$here/policies-$task.md
  [ -s "$out" ] && continue
  runs=()
  for run in $here/policy-runs/*/ experiments/poce-online-check/runs/*/ experiments/poce-model-check/runs/*/; do
    [ -f "$run/eval100-latest.json" ] && [ -f "$run/checkpoints/latest.ckpt" ] && grep -q "data/i17-$task-" "$run/config.txt" && runs+=("${run%/}")
  done
  load=(); [ $task = AntVelocity ] && load=(--load-model "$(ls data/i17-AntVelocity-phi0.8.models/model-*.ckpt)")
  build/trainer/model --data data/i17-$task-phi0.8 --heldout data/heldout-$task-phi0.8 data/heldout-$task-phi0 --members 5 \
    --epochs 30 --deterministic --threads "${THREADS:-2}" "${load[@]}" --policies "${runs[@]}" --policies-only > "$out.tmp" 2> "$here/logs/policies-$task.log"
  mv "$out.tmp" "$out"
done
