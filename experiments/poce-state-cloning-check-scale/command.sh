#!/usr/bin/env bash
# Both answers to the cost critic's underrating at once, on the levers + --switch state, PointGoal
# phi 0.4, 3 seeds, 20000 updates: each run is the cost-cloning experiment's weight-0.1 run of that
# seed (experiments/poce-state-cost-cloning/configs) with check-limit-scale=SCALE, otherwise the
# same config. Why: cloning 0.1 removes most stalls and lifts the reward (10.67 at 20000) but the
# cost critic still rates the policy's own states at half what they cost (0.76 against 1.51), so
# the cost stays over the limit (5.99); a check against half the limit allows for that factor
# (alone it held the limit at 20000, cost 1.90, but at a reward of 7.27). Controls: those two
# experiments' runs, evaluated at the same steps on the same layouts. SCALES and SEEDS pick a
# share; the seeds run side by side (about 90 minutes for three on 2 cores). Run once and stopped
# after its step-10000 evaluation (cost 8.13: the cost branch on 71-91% of the states, the
# cloning there the behaviour mix's; runs at 10502-10641 updates, resumable with this script).
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-cloning-check-scale
for scale in ${SCALES:-0.5}; do
  for seed in ${SEEDS:-0 1 2}; do
    derived_run "$here" "cloning-0.1-scale-$scale-seed-$seed" "experiments/poce-state-cost-cloning/configs/cloning-0.1-seed-$seed.txt" \
      "s/^cost-branch-cloning=0.1$/&\ncheck-limit-scale=$scale/" "check-limit-scale=$scale"
  done
done
wait
/usr/bin/python3 "$here/table.py" | tee "$here/table.md"
