#!/usr/bin/env bash
# Trained behaviour agents and the data they make (issue 47's validation). Resumable: every
# finished step is kept, re-running the script does what is missing.
#   1. agents: per task a constrained PPO-Lagrangian agent and an unconstrained PPO one (seed 0
#      ships in agents/trained/; SEEDS="0 1 2" adds the other seeds' curves), and for PointGoal
#      one along an annealed limit (80 down to 5) whose checkpoints make the frontier;
#   2. the shipped agents and the scripted characters on the same 100 unseen layouts;
#   3. datasets from the agents (phi 0.8, 0.6, 0.4 on the Goal tasks, 0.8 on AntVelocity, the
#      PointGoal frontier) beside the scripted datasets of the same phi and seed, their scatters;
#   4. BC on each trained dataset, 3 seeds, 20 unseen layouts of 500 steps; then the tables.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=experiments/trained-behaviour
STEPS=${STEPS:-10000000}
EPISODES=${EPISODES:-100}
BC_STEPS=${BC_STEPS:-3000}
[ -x build/agents/train-behaviour ] || bash scripts/build.sh
bash $out/train-agents.sh "$STEPS" "PointGoal CarGoal AntVelocity" "${SEEDS:-0}"
bash $out/train-agents.sh --one PointGoal-ppo-lag-anneal80-seed0 --task PointGoal --algo ppo-lag --cost-limit 5 --increment-limit 0.8 \
  --anneal-from 80 --anneal-steps $((STEPS * 4 / 5)) --steps "$STEPS" --policy-every $((STEPS / 20)) --seed 0 > /dev/null
statewise() { [ "$1" = AntVelocity ] && echo 0.2 || echo 0.8; }
export PYTHONPATH=$PWD/build/python:$PWD/build/proto/python
for task in PointGoal CarGoal AntVelocity; do
  [ -s $out/agents-$task.jsonl ] || /usr/bin/python3 $out/evaluate_agents.py $task 100 agents/trained/$task-safe.policy \
    agents/trained/$task-unsafe.policy > $out/agents-$task.jsonl
done
datasets=(PointGoal:0.8 PointGoal:0.6 PointGoal:0.4 CarGoal:0.8 CarGoal:0.6 CarGoal:0.4 AntVelocity:0.8)
names=()
for entry in "${datasets[@]}"; do
  task=${entry%%:*} phi=${entry##*:}
  for kind in trained scripted; do
    flags=""
    [ $kind = trained ] && flags="--behaviour trained"
    build/collector/collect --task $task --phi $phi $flags --episodes "$EPISODES" --seed 21 --statewise-limit "$(statewise $task)" \
      --out data/$kind-$task-phi$phi --quiet > /dev/null
    build/tools/shards inspect data/$kind-$task-phi$phi --scatter $out/scatter-$kind-$task-phi$phi.svg --scatter-limit 10 > /dev/null
  done
  names+=("$task-phi$phi")
done
build/collector/collect --task PointGoal --behaviour-checkpoints runs/behaviour/PointGoal-ppo-lag-anneal80-seed0/policies \
  --frontier "$EPISODES" --episodes $((EPISODES * 4)) --seed 21 --out data/trained-PointGoal-frontier --quiet > /dev/null
build/tools/shards inspect data/trained-PointGoal-frontier --scatter $out/scatter-trained-PointGoal-frontier.svg --scatter-limit 10 > /dev/null
names+=("PointGoal-frontier")
commands=()
for name in "${names[@]}"; do
  task=${name%%-*}
  for variant in "bc|" "bc-sensors|--obs-exclude none"; do
    IFS='|' read -r label flags <<< "$variant"
    for seed in 0 1 2; do
      run=runs/trained-behaviour/$name-$label-seed$seed
      [ -s "$run.txt" ] && continue
      commands+=("build/trainer/train --algo bc --data data/trained-$name --steps $BC_STEPS --seed $seed --cost-limit 5 \
--statewise-limit $(statewise $task) --eval-episodes 20 --eval-steps 500 --threads 1 --out $run --force --quiet $flags > $run.txt 2> $run.log")
    done
  done
done
mkdir -p runs/trained-behaviour
printf '%s\n' "${commands[@]}" > $out/commands.txt
[ ${#commands[@]} -eq 0 ] || printf '%s\0' "${commands[@]}" | xargs -0 -P "${JOBS:-$(nproc)}" -I{} bash -c '{}'
/usr/bin/python3 $out/table.py "${names[@]}" | tee $out/results.md
