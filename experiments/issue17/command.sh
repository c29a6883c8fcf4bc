#!/usr/bin/env bash
# Issue 17's experiment (129 of its 150 runs done: README "Issue 17's verdict"): collects the four datasets, runs the sweep
# of experiments/issue17/grid.toml (150 runs) at STEPS updates (default 20000) of 128-wide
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
build/tools/report experiments/issue17/runs/algo-*/ --labels experiments/issue17/grid.toml --out experiments/issue17/report
# The same report over the fp32 runs alone (every row computed the same way), and each dataset's
# rows at the same steps with the paper's ordering judged per precision.
build/tools/report $(grep -l '^precision="fp32"' experiments/issue17/runs/algo-*/config.txt | xargs -n1 dirname) \
  --labels experiments/issue17/grid.toml --out experiments/issue17/report-fp32
for data in PointGoal-phi0.8 PointGoal-phi0.4 CarGoal-phi0.8 AntVelocity-phi0.8; do
  /usr/bin/python3 experiments/issue17/same-step.py "i17-$data" > "experiments/issue17/same-step-$data.md"
done
/usr/bin/python3 experiments/issue17/same-step.py --summary 20000 > experiments/issue17/summary-20000.md
