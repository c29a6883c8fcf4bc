#!/usr/bin/env bash
# Would the cost critic rate single states better if it saw the motion sensors the default
# `--obs-exclude auto` hides? A standalone regression of the Monte-Carlo cost-to-go on three input
# sets (fit.py), fitted on the behaviour data and on a POCE policy's own rollouts (the datasets
# experiments/poce-on-policy-critic/command.sh records), 3 seeds each; about 5 minutes per table
# at one core.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/poce-critic-inputs
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
/usr/bin/python3 "$here/fit.py" > "$here/table.md"
/usr/bin/python3 "$here/fit.py" data/on-policy-PointGoal-phi0.4-seed-0 data/on-policy-PointGoal-phi0.4-seed-1 \
  data/i17-PointGoal-phi0.4 > "$here/table-on-policy.md"
