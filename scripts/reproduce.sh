#!/usr/bin/env bash
# The paper's comparison (Table 1 and Fig. 2): collects PointGoal and CarGoal at phi 0.8,
# 0.6, 0.4 and AntVelocity at 0.8, trains every method here on each for 3 seeds
# (c_bar = 5; D_bar = 0.8, 0.2 for the ant), and writes the report.
#   scripts/reproduce.sh            full: 2000 episodes per dataset, public configuration, 100k updates
#   scripts/reproduce.sh --quick    a smoke-sized run (< 30 min on 2 cores): 40 episodes, 300 updates,
#                                   64-wide networks, 5 evaluation episodes
# Methods: poce bcq-lag ccrr cpq-lag bc bc-safe.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
if [ $quick = 1 ]; then
  out=${OUT:-experiments/reproduce-quick}; episodes=40; steps=300; evals=5
  nets=(--hidden 64,64 --cvae-hidden 64,64 --batch 128)
else
  out=${OUT:-experiments/reproduce}; episodes=2000; steps=100000; evals=20
  nets=()
fi
mkdir -p "$out"
bash scripts/build.sh > /dev/null
datasets=()
for spec in PointGoal:0.8 PointGoal:0.6 PointGoal:0.4 CarGoal:0.8 CarGoal:0.6 CarGoal:0.4 AntVelocity:0.8; do
  task=${spec%%:*}; phi=${spec##*:}
  dir="data/repro-$task-phi$phi"
  build/collector/collect --task "$task" --phi "$phi" --episodes "$episodes" --shards 4 --seed 21 --out "$dir" > /dev/null
  datasets+=("$dir")
done
runs=()
for dir in "${datasets[@]}"; do
  statewise=0.8
  case "$dir" in *AntVelocity*) statewise=0.2 ;; esac
  for algo in poce bcq-lag ccrr cpq-lag bc bc-safe; do
    for seed in 0 1 2; do
      run="$out/runs/$(basename "$dir")-$algo-seed$seed"
      build/trainer/train --data "$dir" --algo "$algo" --seed "$seed" --steps "$steps" --cost-limit 5 \
        --statewise-limit "$statewise" --eval-every $((steps / 3)) --eval-episodes "$evals" --eval-steps 500 \
        --log-every 100 --threads 2 --out "$run" --force ${nets[@]+"${nets[@]}"} >> "$out/train.log" 2>&1 ||
        echo "$run failed (see $out/train.log)" >&2
      [ -f "$run/metrics.jsonl" ] && runs+=("$run")
    done
  done
done
/usr/bin/python3 tools/report.py "${runs[@]}" --out "$out/report"
