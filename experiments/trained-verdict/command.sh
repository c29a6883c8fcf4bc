#!/usr/bin/env bash
# Issue 49's experiment: collects the trained-agent datasets where missing (the shipped agents of
# agents/trained, experiments/trained-behaviour's settings: 100 episodes, seed 21; the frontier from
# the annealed PointGoal agent's checkpoints, trained there), runs the sweep of grid.toml (141 runs,
# bf16, one thread each), evaluates every finished run's final policy and best.ckpt on 100 unseen
# layouts, and writes the tables and Fig. 2 per dataset. The sweep resumes: re-run to continue.
set -euo pipefail
cd "$(dirname "$0")/../.."
study=experiments/trained-verdict
[ -x build/trainer/train ] || bash scripts/build.sh
for spec in PointGoal:0.8:0.8 PointGoal:0.4:0.8 CarGoal:0.8:0.8 AntVelocity:0.8:0.2; do
  IFS=: read -r task phi dbar <<< "$spec"
  [ -d data/trained-$task-phi$phi ] || build/collector/collect --task $task --phi $phi --behaviour trained --episodes 100 --seed 21 \
    --statewise-limit $dbar --out data/trained-$task-phi$phi --quiet > /dev/null
done
if [ ! -d data/trained-PointGoal-frontier ]; then
  steps=10000000
  bash experiments/trained-behaviour/train-agents.sh --one PointGoal-ppo-lag-anneal80-seed0 --task PointGoal --algo ppo-lag --cost-limit 5 \
    --increment-limit 0.8 --anneal-from 80 --anneal-steps $((steps * 4 / 5)) --steps $steps --policy-every $((steps / 20)) --seed 0 > /dev/null
  build/collector/collect --task PointGoal --behaviour-checkpoints runs/behaviour/PointGoal-ppo-lag-anneal80-seed0/policies \
    --frontier 100 --episodes 400 --seed 21 --out data/trained-PointGoal-frontier --quiet > /dev/null
fi
build/tools/sweep --out $study/runs --grid-file $study/grid.toml --jobs "${JOBS:-2}" || true
bash experiments/tools/evaluate-100.sh $study/runs
/usr/bin/python3 $study/tables.py > $study/results.md
build/tools/report $study/runs/*/ --labels $study/grid.toml --out $study/report > /dev/null
