#!/usr/bin/env bash
# Does behaviour cloning reproduce its data? For PointGoal, CarGoal and AntVelocity at phi 1.0
# and 0.8 (EPISODES episodes each, default 100), the behaviour's own reward over the first 500
# steps of its episodes beside BC's and BC-Safe's at STEPS updates (default 3000) with the
# defaults, 3 seeds, 20 evaluation episodes of 500 steps on layouts the data never used; then
# ablation rows (BC with one mechanism of the default pipeline switched off, and with all of
# them off). AntVelocity is compared on the reward above its healthy bonus (forward velocity
# less control cost). Writes experiments/bc-fidelity/ (or OUT): results.md, every run.
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${STEPS:-3000}
episodes=${EPISODES:-100}
out=${OUT:-experiments/bc-fidelity}
jobs=${JOBS:-$(nproc)}
tasks=(${TASKS:-PointGoal CarGoal AntVelocity})
[ -x build/trainer/train ] || bash scripts/build.sh
mkdir -p "$out/runs"
# name | algo | flags: the defaults, then one mechanism off at a time, then all off.
variants=(
  "bc|bc|"
  "bc-safe|bc-safe|"
  "bc, raw inputs|bc|--no-normalize-obs"
  "bc, motion sensors kept|bc|--obs-exclude none"
  "bc, targets at 1 - 1e-6|bc|--action-target-limit 0.999999"
  "bc, mse loss|bc|--bc-loss mse"
  "bc, all off (the old pipeline)|bc|--no-normalize-obs --obs-exclude none --action-target-limit 0.999999"
)
printf '%s\n' "${variants[@]}" > "$out/variants.txt"
commands=()
for task in "${tasks[@]}"; do
  for phi in 1.0 0.8; do
    data=data/fidelity-$task-phi$phi
    build/collector/collect --task "$task" --phi "$phi" --episodes "$episodes" --shards 2 --jobs "$jobs" --seed 21 --out "$data" \
      > /dev/null
    limit=0.8
    [ "$task" = AntVelocity ] && limit=0.2
    for i in "${!variants[@]}"; do
      IFS='|' read -r _ algo flags <<< "${variants[$i]}"
      for seed in 0 1 2; do
        run=$out/runs/$task-phi$phi-v$i-seed$seed
        [ -s "$run.txt" ] && continue  # finished: re-running the script completes what is missing
        commands+=("build/trainer/train --algo $algo --data $data --steps $steps --seed $seed --cost-limit 5 --statewise-limit $limit \
--eval-episodes 20 --eval-steps 500 --threads 1 --out $run --force $flags > $run.txt 2> $run.log")
      done
    done
  done
done
echo "experiment-bc-fidelity: ${#commands[@]} runs, $jobs at a time" >&2
printf '%s\n' "${commands[@]}" > "$out/commands.txt"
printf '%s\0' "${commands[@]}" | xargs -0 -P "$jobs" -I{} bash -c '{}'
/usr/bin/python3 experiments/bc-fidelity/table.py "$out" "$steps" "${tasks[@]}" | tee "$out/results.md"
