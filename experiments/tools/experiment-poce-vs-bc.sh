#!/usr/bin/env bash
# POCE against behaviour cloning on PointGoal data at phi PHI (default 0.8), c_bar = 5,
# D_bar = 0.8, 3 seeds, evaluated on 20 episodes of 500 steps each; writes
# experiments/poce-vs-bc-STEPS/ (or OUT). ALGOS (default "poce bc bc-safe") picks the methods.
# Sized for one session on 2 cores: STEPS updates (default 3000) with hidden 128x128
# networks and a 256x256 CVAE instead of the public 256x3 and 750x2.
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${STEPS:-3000}
episodes=${EPISODES:-200}
out=${OUT:-experiments/poce-vs-bc-$steps}
phi=${PHI:-0.8}
read -r -a algos <<< "${ALGOS:-poce bc bc-safe}"
data=data/exp-PointGoal-phi$phi
mkdir -p "$out"
build/collector/collect --phi "$phi" --episodes "$episodes" --shards 4 --seed 11 --out "$data" > "$out/dataset.txt"
common=(--data "$data" --steps "$steps" --cost-limit 5 --statewise-limit 0.8 --eval-every $((steps / 3)) --eval-episodes 20
        --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 --threads 2 --log-every 100 --force)
read -r -a extra <<< "${EXTRA_ARGS:-}"  # e.g. EXTRA_ARGS="--alpha 0" for a variant
for algo in "${algos[@]}"; do
  for seed in 0 1 2; do
    build/trainer/train --algo "$algo" --seed "$seed" --out "$out/runs/$algo-seed$seed" "${common[@]}" ${extra[@]+"${extra[@]}"} \
      > "$out/runs-$algo-seed$seed.txt" 2> "$out/runs-$algo-seed$seed.log"
    cat "$out/runs-$algo-seed$seed.txt"
  done
done
/usr/bin/python3 experiments/tools/poce_vs_bc_table.py "$out" "$steps" "$phi" "$data" "${algos[@]}" | tee "$out/results.md"
