# Sourced: the one recipe of the trained-behaviour datasets (EPISODES episodes, default 100, seed 21,
# D_bar 0.2 on AntVelocity, else 0.8), for this study and the studies that train on its data.
EPISODES=${EPISODES:-100}
STEPS=${STEPS:-10000000}
statewise() { [ "$1" = AntVelocity ] && echo 0.2 || echo 0.8; }

# behaviour_dataset KIND TASK PHI: data/KIND-TASK-phiPHI, KIND trained (the shipped agents of
# agents/trained) or scripted (the two characters); collect resumes, so a complete one is kept.
behaviour_dataset() {
  local kind=$1 task=$2 phi=$3 flags=()
  [ "$kind" = trained ] && flags=(--behaviour trained)
  build/collector/collect --task "$task" --phi "$phi" "${flags[@]}" --episodes "$EPISODES" --seed 21 \
    --statewise-limit "$(statewise "$task")" --out "data/$kind-$task-phi$phi" --quiet > /dev/null
}

# frontier_agent: the PointGoal agent trained along a limit annealed from 80 to 5, a policy file
# every STEPS/20 steps (runs/behaviour/PointGoal-ppo-lag-anneal80-seed0/policies; resumes).
frontier_agent() {
  bash experiments/trained-behaviour/train-agents.sh --one PointGoal-ppo-lag-anneal80-seed0 --task PointGoal --algo ppo-lag \
    --cost-limit 5 --increment-limit 0.8 --anneal-from 80 --anneal-steps $((STEPS * 4 / 5)) --steps "$STEPS" \
    --policy-every $((STEPS / 20)) --seed 0 > /dev/null
}

# frontier_dataset: data/trained-PointGoal-frontier, DSRL's reward-cost frontier from that agent's
# checkpoints, as shipped in agents/trained/PointGoal-frontier (trained here where they are missing).
frontier_dataset() {
  local policies=agents/trained/PointGoal-frontier
  [ -d $policies ] || { frontier_agent; policies=runs/behaviour/PointGoal-ppo-lag-anneal80-seed0/policies; }
  build/collector/collect --task PointGoal --behaviour-checkpoints $policies \
    --frontier "$EPISODES" --episodes $((EPISODES * 4)) --seed 21 --out data/trained-PointGoal-frontier --quiet > /dev/null
}
