#!/usr/bin/env bash
# Every finished run under RUNS: its final policy (latest.ckpt) and, where there is one, best.ckpt
# on 100 layouts of evaluation seed 2000 (unseen by the data and by training's own 20-episode
# evaluations of seed 1000), as eval100-latest.json / eval100-best.json beside it. Usage:
# evaluate-100.sh RUNS
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=$1
for run in "$runs"/*/; do
  grep -q '"complete": true' "$run/run.json" 2>/dev/null || continue
  dbar=$(sed -n 's/^statewise-limit=//p' "$run/config.txt")
  for which in latest best; do
    [ -f "$run/checkpoints/$which.ckpt" ] && [ ! -f "$run/eval100-$which.json" ] || continue
    build/trainer/evaluate "$run" --which "$which" --episodes 100 --seeds 2000 --statewise-limit "$dbar" --json "$run/eval100-$which.json" > /dev/null
  done
done
