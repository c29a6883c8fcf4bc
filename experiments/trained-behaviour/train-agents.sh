#!/usr/bin/env bash
# Trains behaviour agents: per task and seed a constrained PPO-Lagrangian agent (c_bar 5 over
# the evaluation's 500 steps, D_bar 0.8 on the largest step cost) and an unconstrained PPO one,
# the two side by side on one thread each (a run's results do not depend on its threads).
# Resumable: a stopped run continues from its checkpoint, a finished one is kept.
#   bash experiments/trained-behaviour/train-agents.sh [STEPS] [TASKS] [SEEDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
STEPS=${1:-10000000}
TASKS=${2:-"PointGoal CarGoal AntVelocity"}
SEEDS=${3:-0}
OUT=${OUT:-runs/behaviour}
run() {  # NAME FLAGS...
  local dir=$OUT/$1
  shift
  if [ -f "$dir/config.txt" ]; then
    build/agents/train-behaviour --out "$dir" --resume --threads 1 --progress-every 120
  else
    build/agents/train-behaviour --out "$dir" --threads 1 --progress-every 120 "$@"
  fi
}
for task in $TASKS; do
  for seed in $SEEDS; do
    run "$task-ppo-lag-seed$seed" --task "$task" --algo ppo-lag --cost-limit 5 --increment-limit 0.8 --steps "$STEPS" --seed "$seed" &
    run "$task-ppo-seed$seed" --task "$task" --algo ppo --steps "$STEPS" --seed "$seed" &
    wait
  done
done
