#!/usr/bin/env bash
# Issue 36's validation before use: the dynamics model fitted on issue 17's phi 0.8 datasets,
# its H-step discounted cost from the recorded actions of held-out episodes (phi 0.8, and the
# shifted reckless phi 0) against the truth and a plain cost-to-go regression on (s, M, a).
# Levers here: Gaussian NLL or MSE heads, the horizon, the members' mean or max. Needs the
# i17-* datasets (experiments/poce-online-check/command.sh collects them).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
mkdir -p "$here/logs"
for task in PointGoal CarGoal AntVelocity; do
  build/collector/collect --task $task --phi 0.8 --episodes 50 --shards 1 --seed 99 --out data/heldout-$task-phi0.8 > /dev/null
  build/collector/collect --task $task --phi 0 --episodes 50 --shards 1 --seed 98 --out data/heldout-$task-phi0 > /dev/null
  for heads in nll mse; do
    out=$here/$task-$heads.md
    [ -s "$out" ] && continue
    flags=(); [ $heads = mse ] && flags=(--deterministic)
    build/trainer/model --data data/i17-$task-phi0.8 --heldout data/heldout-$task-phi0.8 data/heldout-$task-phi0 --members 5 \
      --epochs 30 --horizon 25 50 100 --threads 2 "${flags[@]}" > "$out.tmp" 2> "$here/logs/$task-$heads.log"
    mv "$out.tmp" "$out"
  done
done
