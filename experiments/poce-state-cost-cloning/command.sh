#!/usr/bin/env bash
# Cloning on the cost branch (--cost-branch-cloning W) on the levers + --switch state, PointGoal
# phi 0.4, 3 seeds, 20000 updates: each run is issue 17's levers + state run of that seed
# (experiments/issue17/runs) with cost-branch-cloning=W, otherwise the same config; the control
# is that run, evaluated at the same steps on the same layouts. Why: the traces (evaluate
# --trace) show the policy stopping inside a hazard for up to 235 steps, every such state on
# the cost branch, whose critic rates the stop at about 2 against the 26-35 it then costs; the
# data never stops there, so the cost critic's minimiser is an action the data never took.
# Then the step-20000 policies of both are traced on the same layouts (traces/, not kept) for
# table.py. WEIGHTS and SEEDS pick a share; the seeds run side by side. Run with WEIGHTS=1 first and
# stopped after its step-5000 evaluation (cost 9.22: cloning of the behaviour mix), then the default.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-cost-cloning
mkdir -p "$here/traces"
for weight in ${WEIGHTS:-0.1}; do
  for seed in ${SEEDS:-0 1 2}; do
    derived_run "$here" "cloning-$weight-seed-$seed" "$(state_switch_run "$seed")/config.txt" \
      "s/^crpo-tolerance=0$/&\ncost-branch-cloning=$weight/" "cost-branch-cloning=$weight"
  done
done
wait
for seed in ${SEEDS:-0 1 2}; do
  build/trainer/evaluate "$(state_switch_run "$seed")" --which latest --episodes 20 --eval-steps 500 --trace "$here/traces/control-seed-$seed.csv" > /dev/null
  for weight in ${WEIGHTS:-0.1}; do
    build/trainer/evaluate "$here/runs/cloning-$weight-seed-$seed" --which latest --episodes 20 --eval-steps 500 \
      --trace "$here/traces/cloning-$weight-seed-$seed.csv" > /dev/null
  done
done
/usr/bin/python3 "$here/table.py" | tee "$here/table.md"
