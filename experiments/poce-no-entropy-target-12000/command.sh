#!/usr/bin/env bash
# One seed of POCE with its levers, a learnt alpha in the actor only and Eq. 9's plain reward
# target (no entropy), 12000 updates (2 cores, AMD EPYC).
set -euo pipefail
cd "$(dirname "$0")/../.."
build/trainer/train --data data/diag-PointGoal-phi0.8 --steps 12000 --eval-every 3000 --eval-episodes 20 --eval-steps 500 \
  --hidden 128,128 --cvae-hidden 256,256 --threads 2 --seed 0 --log-every 500 --cost-limit 5 --statewise-limit 0.8 \
  --reward-scale auto --tau 0.05 --per-step-threshold --cost-twin mean --check-aggregation mean --alpha-lr 3e-4 \
  --no-entropy-in-target --out experiments/poce-no-entropy-target-12000/run --force
