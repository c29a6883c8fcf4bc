#!/usr/bin/env bash
# Cal-QL's Monte-Carlo floor (--calql) on the levers + --switch state, PointGoal phi 0.4, 3 seeds,
# 10000 updates: each run is issue 17's 20000-update levers + state run of that seed
# (experiments/issue17/runs) with calql=true and --steps 10000; the control is that run's own
# evaluation and diagnostics at step 10000 (same seed, same thread count: the same updates).
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-state-calql-10000
mkdir -p "$here/configs"
for seed in ${SEEDS:-0 1 2}; do
  base=$(state_switch_run "$seed")
  sed 's/^calql=false$/calql=true/' "$base/config.txt" > "$here/configs/seed-$seed.txt"
  [ -f "$here/runs/seed-$seed/run.json" ] && grep -q '"complete": true' "$here/runs/seed-$seed/run.json" && continue
  build/trainer/train --config "$here/configs/seed-$seed.txt" --steps 10000 --out "$here/runs/seed-$seed"
done
