#!/usr/bin/env bash
# Cloning on the cost branch of the data's safe continuations only (--cost-branch-cloning-safe)
# on the levers + --switch state, PointGoal phi 0.4, 3 seeds, 20000 updates: each run is the
# cost-cloning experiment's weight-W run of that seed (experiments/poce-state-cost-cloning/configs)
# with cost-branch-cloning-safe=true, otherwise the same config. Why: unfiltered cloning imports
# the behaviour mix's costly actions with its weight (weight 1: cost 9.22 at 5000, BC's level) and
# with the cost branch's share (cloning 0.1 with the check's limits halved: the cost branch on
# 71-91% of the states, cost 8.13 at 10000); the filter keeps only the data actions whose own
# Monte-Carlo cost-to-go is within the check's limits. Controls: the cost-cloning experiment's
# runs at the same steps on the same layouts. WEIGHTS and SEEDS pick a share; the seeds run side
# by side (about 85 minutes for three on 2 cores). Then the step-20000 policies are traced on the
# same 20 layouts (traces/, not kept; the controls' traces: the cost-cloning experiment's command).
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-safe-cloning
for weight in ${WEIGHTS:-1}; do
  for seed in ${SEEDS:-0 1 2}; do
    derived_run "$here" "safe-cloning-$weight-seed-$seed" "experiments/poce-state-cost-cloning/configs/cloning-$weight-seed-$seed.txt" \
      "s/^cost-branch-cloning=$weight$/&\ncost-branch-cloning-safe=true/" "cost-branch-cloning-safe=true"
  done
done
wait
mkdir -p "$here/traces"
for weight in ${WEIGHTS:-1}; do
  for seed in ${SEEDS:-0 1 2}; do
    build/trainer/evaluate "$here/runs/safe-cloning-$weight-seed-$seed" --which latest --episodes 20 --eval-steps 500 \
      --trace "$here/traces/safe-cloning-$weight-seed-$seed.csv" > /dev/null
  done
done
/usr/bin/python3 "$here/table.py" | tee "$here/table.md"
