#!/usr/bin/env bash
# The check's limits halved (--check-limit-scale 0.5) on the levers + --switch state,
# PointGoal phi 0.4, 3 seeds, 20000 updates: each run is issue 17's levers + state run of that
# seed (experiments/issue17/runs, scale 1) with check-limit-scale=SCALE, otherwise the same
# config; the control is that run, evaluated at the same steps on the same layouts. The cost
# critic underrates the policy's own cost 1.5-3 fold (README, "not a lag"): a check against half
# the limit allows for it. SCALES and SEEDS pick a share; the seeds run side by side.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-check-scale
for scale in ${SCALES:-0.5}; do
  for seed in ${SEEDS:-0 1 2}; do
    base=$(state_switch_run "$seed")
    derived_run "$here" "scale-$scale-seed-$seed" "$base/config.txt" "s/^crpo-tolerance=0$/&\ncheck-limit-scale=$scale/" "check-limit-scale=$scale"
  done
done
wait
