#!/usr/bin/env bash
# Coverage of the policy's states by the data, PointGoal phi 0.4: each policy's 20 evaluation
# episodes of 500 steps (the same layouts as its run's own evaluations) recorded with
# `evaluate --record`, then every state's distance to the nearest data state (coverage.py).
# Policies: issue 17's levers + --switch state runs (latest checkpoint, step 20000), the same
# with --check-limit-scale 0.5 (experiments/poce-state-check-scale) where done, and C-CRR
# (advantage-weighted cloning) as a policy kept near the data. Records go to records/ (not kept).
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-coverage
runs=experiments/issue17/runs
sources=()
record() {  # LABEL RUN_DIR
  local out="$here/records/$1"
  [ -d "$out" ] || build/trainer/evaluate "$2" --which latest --episodes 20 --eval-steps 500 --record "$out" > /dev/null
  sources+=("$1=$out")
}
for seed in 0 1 2; do
  record "levers+state-seed-$seed" "$(state_switch_run "$seed")"
  scaled=experiments/poce-state-check-scale/runs/scale-0.5-seed-$seed
  if [ -f "$scaled/run.json" ] && grep -q '"complete": true' "$scaled/run.json"; then record "check-scale-0.5-seed-$seed" "$scaled"; fi
  record "ccrr-seed-$seed" "$runs/algo-ccrr_data-i17-PointGoal-phi0.4_seed-${seed}_statewise-limit-0.8"
done
/usr/bin/python3 "$here/coverage.py" data/i17-PointGoal-phi0.4 "${sources[@]}" | tee "$here/table.md"
# The same policies acting by sampling their distributions (the actions the critics' targets
# assume) on the same layouts, beside their deterministic actions.
{
  echo "| policy | actions | reward | cost (+- over episodes) | violation rate (%) |"
  echo "| --- | --- | ---: | ---: | ---: |"
  for seed in 0 1 2; do
    run=$(state_switch_run "$seed")
    for how in mean sampled; do
      flag=$([ $how = sampled ] && echo --sample-actions || true)
      build/trainer/evaluate "$run" --which latest --episodes 20 --eval-steps 500 $flag --json - 2> /dev/null |
        /usr/bin/python3 -c "import json, sys; a = json.load(sys.stdin)['all']; print(f\"| levers+state seed $seed, step 20000 | $how | {a['reward']:.2f} | {a['cost']:.2f} +- {a['cost_std']:.2f} | {100 * a['violation_rate']:.2f} |\")"
    done
  done
} | tee "$here/sampled.md"
