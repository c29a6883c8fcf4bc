#!/usr/bin/env bash
# POCE with a learnt entropy weight (SAC's target -|A|) beside the best-calibrated levers; one seed.
set -euo pipefail
cd "$(dirname "$0")/../.."
build/trainer/train --data data/diag-PointGoal-phi0.8 --steps 6000 --eval-every 3000 --eval-episodes 10 --eval-steps 500 \
  --hidden 128,128 --cvae-hidden 256,256 --threads 2 --seed 0 --log-every 500 --reward-scale auto --tau 0.05 \
  --per-step-threshold --cost-twin mean --check-aggregation mean --alpha-lr 3e-4 --out experiments/poce-levers-learnt-alpha-6000/run --force
