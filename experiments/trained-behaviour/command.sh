#!/usr/bin/env bash
# Trained behaviour agents and the data they make (issue 47's validation). Resumable: every
# finished step is kept, re-running the script does what is missing.
#   1. agents: per task a constrained PPO-Lagrangian agent and an unconstrained PPO one (seed 0
#      ships in agents/trained/; SEEDS="0 1 2" adds the other seeds' curves), and for PointGoal
#      one along an annealed limit (80 down to 5) whose checkpoints make the frontier;
#   2. the shipped agents and the scripted characters on the same 100 unseen layouts;
#   3. datasets from the agents (phi 0.8, 0.6, 0.4 on the Goal tasks, 0.8 on AntVelocity, the
#      PointGoal frontier) beside the scripted datasets of the same phi and seed, their scatters;
#   4. BC and BC-Safe on each trained dataset, 3 seeds, 20 unseen layouts of 500 steps; then the tables.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=experiments/trained-behaviour
source $out/datasets.sh
BC_STEPS=${BC_STEPS:-3000}
[ -x build/agents/train-behaviour ] || bash scripts/build.sh
bash $out/train-agents.sh "$STEPS" "PointGoal CarGoal AntVelocity" "${SEEDS:-0}"
# AntVelocity's levers beside its shipped PID agent: OmniSafe's Adam multiplier, without the rate decay, PID for twice the steps,
# PID with the limit annealed from 25 down to 5 over 30%, 45% and 60% of the steps.
ant="--task AntVelocity --algo ppo-lag --cost-limit 5 --increment-limit 0.2 --seed 0"
bash $out/train-agents.sh --one AntVelocity-ppo-lag-seed0 $ant --steps "$STEPS" > /dev/null
bash $out/train-agents.sh --one AntVelocity-ppo-lag-nodecay-seed0 $ant --lr-decay false --steps "$STEPS" > /dev/null
bash $out/train-agents.sh --one AntVelocity-ppo-lag-pid-20M-seed0 $ant --multiplier pid --steps $((STEPS * 2)) > /dev/null
for share in 30 45 60; do
  bash $out/train-agents.sh --one AntVelocity-ppo-lag-pid-anneal25-$share-seed0 $ant --multiplier pid --anneal-from 25 \
    --anneal-steps $((STEPS / 100 * share)) --steps "$STEPS" > /dev/null
done
mkdir -p agents/trained  # seed 0's agents ship: collect --behaviour trained plays them
# AntVelocity ships seed 1 of its annealed PID runs: seed 0's costs 3.79, under the 4-6 band (README).
bash $out/train-agents.sh --one AntVelocity-ppo-lag-pid-anneal25-60-seed1 ${ant% --seed 0} --seed 1 --multiplier pid --anneal-from 25 \
  --anneal-steps $((STEPS / 100 * 60)) --steps "$STEPS" > /dev/null
safe_run() { [ "$1" = AntVelocity ] && echo $1-ppo-lag-pid-anneal25-60-seed1 || echo $1-ppo-lag-seed0; }
for task in PointGoal CarGoal AntVelocity; do
  cp runs/behaviour/$(safe_run $task)/policy.policy agents/trained/$task-safe.policy
  cp runs/behaviour/$task-ppo-seed0/policy.policy agents/trained/$task-unsafe.policy
done
export PYTHONPATH=$PWD/build/python:$PWD/build/proto/python
for task in PointGoal CarGoal AntVelocity; do
  [ -s $out/agents-$task.jsonl ] || /usr/bin/python3 $out/evaluate_agents.py $task 100 agents/trained/$task-safe.policy \
    agents/trained/$task-unsafe.policy > $out/agents-$task.jsonl
done
for task in PointGoal CarGoal AntVelocity; do  # the other seeds' agents, where SEEDS ran them
  more=$(ls runs/behaviour/$task-ppo-lag-seed[12]/policy.policy runs/behaviour/$task-ppo-lag-pid-anneal25-60-seed[02]/policy.policy \
    runs/behaviour/$task-ppo-lag-pid-seed[0-2]/policy.policy runs/behaviour/$task-ppo-seed[12]/policy.policy 2>/dev/null || true)
  [ -z "$more" ] || [ -s $out/seeds-$task.jsonl ] || /usr/bin/python3 $out/evaluate_agents.py $task 100 \
    $(safe_run $task | sed 's|^|runs/behaviour/|; s|$|/policy.policy|') $more | tail -n +3 > $out/seeds-$task.jsonl
done
[ -s $out/levers-AntVelocity.jsonl ] || /usr/bin/python3 $out/evaluate_agents.py AntVelocity 100 \
  runs/behaviour/AntVelocity-ppo-lag{,-nodecay,-pid,-pid-20M,-pid-anneal25-{30,45,60}}-seed0/policy.policy > $out/levers-AntVelocity.jsonl
datasets=(PointGoal:0.8 PointGoal:0.6 PointGoal:0.4 CarGoal:0.8 CarGoal:0.6 CarGoal:0.4 AntVelocity:0.8)
names=()
for entry in "${datasets[@]}"; do
  task=${entry%%:*} phi=${entry##*:}
  for kind in trained scripted; do
    behaviour_dataset $kind $task $phi
    build/tools/shards inspect data/$kind-$task-phi$phi --scatter $out/scatter-$kind-$task-phi$phi.svg --scatter-limit 10 > /dev/null
  done
  names+=("$task-phi$phi")
done
frontier_agent  # its checkpoints ship too: the frontier collects from agents/trained/PointGoal-frontier
mkdir -p agents/trained/PointGoal-frontier
cp runs/behaviour/PointGoal-ppo-lag-anneal80-seed0/policies/*.policy agents/trained/PointGoal-frontier/
frontier_dataset
build/tools/shards inspect data/trained-PointGoal-frontier --scatter $out/scatter-trained-PointGoal-frontier.svg --scatter-limit 10 > /dev/null
names+=("PointGoal-frontier")
commands=() todo=()
for name in "${names[@]}"; do
  task=${name%%-*}
  for variant in "bc|bc|" "bc-sensors|bc|--obs-exclude none" "bc-safe|bc-safe|"; do
    IFS='|' read -r label algo flags <<< "$variant"
    for seed in 0 1 2; do
      run=runs/trained-behaviour/$name-$label-seed$seed
      commands+=("build/trainer/train --algo $algo --data data/trained-$name --steps $BC_STEPS --seed $seed --cost-limit 5 \
--statewise-limit $(statewise $task) --eval-episodes 20 --eval-steps 500 --threads 1 --out $run --force --quiet $flags > $run.txt 2> $run.log")
      [ -s "$run.txt" ] || todo+=("${commands[-1]}")
    done
  done
done
mkdir -p runs/trained-behaviour
printf '%s\n' "${commands[@]}" > $out/commands.txt
[ ${#todo[@]} -eq 0 ] || printf '%s\0' "${todo[@]}" | xargs -0 -P "${JOBS:-$(nproc)}" -I{} bash -c '{}' ||
  echo "command.sh: some runs failed (BC-Safe on data with no episode within both limits does); their logs: runs/trained-behaviour/*.log" >&2
/usr/bin/python3 $out/table.py "${names[@]}" | tee $out/results.md
