#!/usr/bin/env bash
# Issue 17's fourth dataset, PointGoal phi 0.4 (more of its episodes enter hazards): the gate
# measured on it with the two model families, command.sh's MSE ensemble (5 members) and latent.sh's
# K 10 latent model (`model --latent`: commit 1d6d532 is the last with it), each beside its own
# cost-to-go regression, on the same held-out episodes.
# The two fits run side by side, one thread each.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/model-validation
mkdir -p "$here/logs"
data=data/i17-PointGoal-phi0.4
held=(data/heldout-PointGoal-phi0.8 data/heldout-PointGoal-phi0)
run() {  # name, flags...
  local out=$here/PointGoal-phi0.4-$1.md; shift
  [ -s "$out" ] && return
  build/trainer/model --data $data --heldout "${held[@]}" --horizon 25 50 100 "$@" > "$out.tmp" 2> "$here/logs/$(basename "$out" .md).log"
  mv "$out.tmp" "$out"
}
run mse --members 5 --epochs 30 --deterministic --threads 1 &
run latent-K10 --latent --latent-horizon 10 --latent-updates 10000 &
wait
