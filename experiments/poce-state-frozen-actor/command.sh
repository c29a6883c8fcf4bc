#!/usr/bin/env bash
# Does the cost critic underrate the policy's own cost because it lags a moving actor? Issue
# 17's 20000-update levers + --switch state runs on PointGoal phi 0.4 (seeds 0 and 1), continued
# from their step-20000 checkpoint for 5000 more updates with the actor frozen (--actor-lr
# 1e-12): every critic keeps training on the same policy, whose evaluation at step 25000 is the
# same episodes on the same states as at 20000. Needs the runs' checkpoints
# (experiments/issue17/runs/*/checkpoints, not committed: `build/tools/sweep --index I` remakes
# them); SEEDS picks a share.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-frozen-actor
for seed in ${SEEDS:-0 1}; do
  base=$(state_switch_run "$seed")
  run=$here/runs/seed-$seed
  [ -f "$run/run.json" ] && grep -q '"complete": true' "$run/run.json" && grep -q '^steps=25000$' "$run/config.txt" && continue
  rm -rf "$run" && mkdir -p "$here/runs" && cp -r "$base" "$run"
  build/trainer/train --out "$run" --resume --actor-lr 1e-12 --steps 25000
done
