#!/usr/bin/env bash
# Issue 36's latent lever (`model --latent`, removed: run this at commit 1d6d532, the last with it): a TD-MPC-style model (encoder, latent step, reward and cost head;
# no observation predicted) trained on K-step sequences of the phi 0.8 data, its H-step cost from
# the same held-out recorded actions as command.sh, beside the cost-to-go regression (the same
# seed: its rows equal command.sh's). One thread per task; tasks side by side.
# K: steps unrolled per training sequence, RHO: step t's weight rho^t (TD-MPC: K 5, rho 0.5),
# UPDATES: batches of 256 sequences, HORIZONS: the validation's H.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
mkdir -p "$here/logs"
K=${K:-10} RHO=${RHO:-0.9}
name=latent-K$K; [ "$RHO" = 0.9 ] || name=$name-rho$RHO
for task in ${TASKS:-PointGoal CarGoal}; do
  out=$here/$task-$name.md
  [ -s "$out" ] && continue
  build/trainer/model --data data/i17-$task-phi0.8 --heldout data/heldout-$task-phi0.8 data/heldout-$task-phi0 --latent \
    --latent-horizon "$K" --latent-rho "$RHO" --latent-updates "${UPDATES:-10000}" --horizon ${HORIZONS:-25 50 100} \
    > "$out.tmp" 2> "$here/logs/$task-$name.log" &&
    mv "$out.tmp" "$out" &
done
wait
