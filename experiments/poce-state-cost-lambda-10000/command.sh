#!/usr/bin/env bash
# Eq. 11's lambda (--cost-lambda: the cost critics' in-distribution weight; 1 - lambda pulls
# Q^c, Q^D at the policy's actions up to the max over CVAE actions) on the levers + --switch
# state, PointGoal phi 0.4, 3 seeds, 10000 updates: each run is issue 17's 20000-update levers +
# state run of that seed (experiments/issue17/runs, lambda 0.995 as the public code) with
# cost-lambda=L and --steps 10000; the control is that run's own evaluation at step 10000.
# LAMBDAS and SEEDS pick a share (two shares run side by side at one core each).
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-cost-lambda-10000
mkdir -p "$here/configs"
for lambda in ${LAMBDAS:-0.9 0.7}; do
  for seed in ${SEEDS:-0 1 2}; do
    base=$(state_switch_run "$seed")
    name=lambda-$lambda-seed-$seed
    sed "s/^cost-lambda=0.995$/cost-lambda=$lambda/" "$base/config.txt" > "$here/configs/$name.txt"
    grep -q "^cost-lambda=$lambda$" "$here/configs/$name.txt"
    [ -f "$here/runs/$name/run.json" ] && grep -q '"complete": true' "$here/runs/$name/run.json" && continue
    build/trainer/train --config "$here/configs/$name.txt" --steps 10000 --out "$here/runs/$name"
  done
done
