#!/usr/bin/env bash
# POCE's critics against the Monte-Carlo values, log pi, CQL's penalty and the reward branch's
# share at the end of each complete POCE run of issue 17's grid (experiments/issue17/poce-diagnostics.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=experiments/issue17/runs
specs=()
for dir in "$runs"/algo-poce_*; do
  name=$(basename "$dir")
  grep -q '"complete": true' "$dir/run.json" 2>/dev/null || continue
  label=$(echo "$name" | sed -E 's/algo-poce_//; s/alpha-lr-0.0003_check-aggregation-mean_//; s/cost-twin-mean_//; s/entropy-in-target-false_per-step-threshold-true_reward-scale-auto_//; s/_statewise-limit-[0-9.]+//; s/_tau-0.05/ (levers)/; s/data-i17-//')
  specs+=("$name=$label")
done
/usr/bin/python3 experiments/poce-lever-diagnostics-6000/table.py "$runs" "${specs[@]}"
