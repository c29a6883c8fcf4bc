#!/usr/bin/env bash
# Issue 17's experiment (not yet run to completion): collects the four datasets, runs the sweep
# of experiments/issue17/grid.toml (114 runs) at STEPS updates (default 20000) of 128-wide
# networks, 20 evaluation episodes of 500 steps, and writes the report. Re-run it to continue.
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${STEPS:-20000}
for spec in PointGoal:0.8 PointGoal:0.4 CarGoal:0.8 AntVelocity:0.8; do
  task=${spec%%:*}; phi=${spec##*:}
  build/collector/collect --task "$task" --phi "$phi" --episodes 200 --seed 41 --out "data/i17-$task-phi$phi" > /dev/null
done
build/tools/sweep --out experiments/issue17/runs --grid-file experiments/issue17/grid.toml --jobs "${JOBS:-2}" -- \
  --steps "$steps" --eval-every $((steps / 4)) --eval-episodes 20 --eval-steps 500 --hidden 128,128 --cvae-hidden 256,256 \
  --log-every 500 --threads 1 || true
build/tools/report experiments/issue17/runs/algo-*/ --out experiments/issue17/report
