#!/usr/bin/env bash
# Issue 34's experiment: collects issue 17's four datasets (bit for bit the same), runs the sweep of
# experiments/poce-online-check/grid.toml at 20000 updates (128-wide networks but for the last
# table's public sizes, 20 evaluation episodes of 500 steps every 5000), evaluates every finished
# run's final policy (latest.ckpt) and best.ckpt on 100 unseen layouts, and writes the tables.
# The sweep resumes: re-run it to continue.
set -euo pipefail
cd "$(dirname "$0")/../.."
study=experiments/poce-online-check
for spec in PointGoal:0.8 PointGoal:0.4 CarGoal:0.8 AntVelocity:0.8; do
  task=${spec%%:*}; phi=${spec##*:}
  [ -d "data/i17-$task-phi$phi" ] || build/collector/collect --task "$task" --phi "$phi" --episodes 200 --seed 41 --out "data/i17-$task-phi$phi" > /dev/null
done
build/tools/sweep --out $study/runs --grid-file $study/grid.toml --jobs "${JOBS:-2}" -- \
  --steps "${STEPS:-20000}" --eval-every 5000 --eval-episodes 20 --eval-steps 500 --log-every 500 --threads 1 || true
bash $study/evaluate-100.sh
/usr/bin/python3 $study/tables.py > $study/results.md
