#!/usr/bin/env bash
# The cost critics' Bellman targets bounded below by the data's own Monte-Carlo cost-to-go
# (--cost-mc-floor) on the levers + --switch state, PointGoal phi 0.4, 3 seeds, 20000 updates:
# each run is issue 17's per-state run of that seed (its config.txt) with cost-mc-floor=true,
# otherwise the same. Why (experiments/poce-on-policy-critic): the cost critic underrates the
# policy's cost most on the states it rates safest (a quarter to a third of their Monte-Carlo
# value in its lowest quartile), where the cost comes many steps later, also when fitted on the
# policy's own rollouts. Controls: issue 17's runs at the same steps on the same layouts.
# SEEDS picks a share; the seeds run side by side (resumable: re-run to continue).
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-cost-floor
for seed in ${SEEDS:-0 1 2}; do
  base=$(state_switch_run "$seed")
  derived_run "$here" "cost-floor-seed-$seed" "$base/config.txt" \
    "s/^clip-cost-targets=true$/&\ncost-mc-floor=true/" "cost-mc-floor=true"
done
wait
