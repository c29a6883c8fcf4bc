#!/usr/bin/env bash
# Trains behaviour agents: per task and seed a constrained PPO-Lagrangian agent (c_bar 5 over
# the evaluation's 500 steps, D_bar on the largest step cost as the paper's grid: 0.8 for the
# Goal tasks, 0.2 for AntVelocity, whose agent uses the PID multiplier and a limit annealed
# from 25 down to 5 over the first 60% of the steps) and an unconstrained PPO one,
# JOBS runs at a time on one thread each (a run's results do not depend on its threads).
# Resumable: a stopped run continues from its checkpoint, a finished one is kept.
#   bash experiments/trained-behaviour/train-agents.sh [STEPS] [TASKS] [SEEDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ "${1:-}" = "--one" ]; then  # --one NAME FLAGS...: one run, resumed where it has a config
  dir=${OUT:-runs/behaviour}/$2
  shift 2
  if [ -f "$dir/config.txt" ]; then exec build/agents/train-behaviour --out "$dir" --resume --threads 1 --progress-every 300; fi
  exec build/agents/train-behaviour --out "$dir" --threads 1 --progress-every 300 "$@"
fi
STEPS=${1:-10000000}
TASKS=${2:-"PointGoal CarGoal AntVelocity"}
SEEDS=${3:-0}
for seed in $SEEDS; do
  for task in $TASKS; do
    statewise=0.8 rule=""
    # AntVelocity: the PID multiplier and the annealed limit, the levers that bring it within 20% of the limit (README)
    [ "$task" = AntVelocity ] && statewise=0.2 rule="-pid-anneal25-60 --multiplier pid --anneal-from 25 --anneal-steps $((STEPS / 100 * 60))"
    echo "$task-ppo-lag${rule%% *}-seed$seed --task $task --algo ppo-lag ${rule#* } --cost-limit 5 --increment-limit $statewise --steps $STEPS --seed $seed"
    echo "$task-ppo-seed$seed --task $task --algo ppo --steps $STEPS --seed $seed"
  done
done | xargs -P "${JOBS:-$(nproc)}" -L 1 bash "$0" --one
