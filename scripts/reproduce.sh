#!/usr/bin/env bash
# The paper's evaluation from one command: collects PointGoal and CarGoal at phi 0.8, 0.6,
# 0.4 and AntVelocity at 0.8, runs the sweep of scripts/grids/paper.toml (Table 1 and Fig. 2:
# every method on every dataset; Table 2: phi 0.8 at D_bar 0.6 and 0.4; Fig. 3: POCE over
# phi x D_bar; Fig. 4: POCE-Qr and POCE-Qx; 3 seeds each; c_bar = 5) and writes the report
# (Markdown, HTML, SVG, PNG, PDF) from the run directories.
#   scripts/reproduce.sh            full: 2000 episodes per dataset, public configuration, 100k updates
#   scripts/reproduce.sh --quick    a smoke-sized run (< 30 min on 2 cores): 40 episodes, 300 updates,
#                                   64-wide networks, 5 evaluation episodes
# Re-running it finishes what is missing (finished runs are skipped, interrupted ones resumed).
# JOBS (default: the cores) runs that many at a time, one thread each. Each stage says where it
# is on standard error: collect and sweep print their own progress (redrawn on a terminal, a
# line every PROGRESS_EVERY seconds, default 30, in a log).
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
if [ $quick = 1 ]; then
  out=${OUT:-experiments/reproduce-quick}; episodes=40; steps=300; evals=5
  budget=(--hidden 64,64 --cvae-hidden 64,64 --batch 128)
else
  out=${OUT:-experiments/reproduce}; episodes=2000; steps=100000; evals=20
  budget=()
fi
jobs=${JOBS:-$(nproc)}
every=${PROGRESS_EVERY:-30}
started=$SECONDS
stage() { echo "reproduce: [$1/4] $2 ($(( (SECONDS - started) / 60 )) min so far)" >&2; }
mkdir -p "$out"
stage 1 "building"
bash scripts/build.sh > /dev/null
datasets=(PointGoal:0.8 PointGoal:0.6 PointGoal:0.4 CarGoal:0.8 CarGoal:0.6 CarGoal:0.4 AntVelocity:0.8)
for k in "${!datasets[@]}"; do
  spec=${datasets[$k]}; task=${spec%%:*}; phi=${spec##*:}
  stage 2 "collecting dataset $((k + 1)) of ${#datasets[@]}: $task at phi $phi, $episodes episodes"
  build/collector/collect --task "$task" --phi "$phi" --episodes "$episodes" --shards 4 --seed 21 \
    --out "data/repro-$task-phi$phi" --progress-every "$every" > /dev/null
done
stage 3 "training: the sweep of scripts/grids/paper.toml, $jobs at a time"
status=0
build/tools/sweep --out "$out/runs" --grid-file scripts/grids/paper.toml --jobs "$jobs" --progress-every "$every" -- \
  --steps "$steps" --eval-every $((steps / 3)) --eval-episodes "$evals" --eval-steps 500 --log-every 100 --threads 1 \
  ${budget[@]+"${budget[@]}"} || status=$?  # a failed run is reported (logs in $out/runs/logs) and the report made of the rest
stage 4 "the report"
build/tools/report "$out"/runs/algo-*/ --out "$out/report" > /dev/null
echo "reproduce: $out/report/index.html (table.md, figures as SVG, PNG and PDF)"
exit $status
