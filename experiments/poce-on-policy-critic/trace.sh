#!/usr/bin/env bash
# Traces of this experiment's critics of one fixed policy (issue 17's step-20000 checkpoint,
# fitted on the behaviour data, and this experiment's, fitted on the policy's own rollouts by
# Bellman and, where MC_FIT ran, by regression on their returns) on
# the same 200 episodes of 1000 steps: acting by the policy's mean on the evaluation layouts
# (seed 1000; its first 20 episodes are the runs' evaluation), and by sampling on the recorded
# rollouts' layouts (seed 7000: the recorded data's own episodes). traces/ is not committed;
# traces.py summarises them.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-on-policy-critic
mkdir -p "$here/traces"
for seed in ${SEEDS:-0 1}; do
  base=$(state_switch_run "$seed")
  for critic in behaviour-data own-rollouts mc-fit; do
    run=$base
    [ "$critic" = own-rollouts ] && run=$here/runs/seed-$seed
    [ "$critic" = mc-fit ] && run=$here/runs/mc-fit-seed-$seed
    [ -f "$run/checkpoints/latest.ckpt" ] || continue
    for acting in mean:1000 sampled:7000; do
      mode=${acting%%:*}; eval_seed=${acting##*:}
      out=$here/traces/$critic-$mode-seed-$seed.csv
      [ -f "$out" ] && continue
      extra=(); [ "$mode" = sampled ] && extra=(--sample-actions)
      build/trainer/evaluate "$run" --which latest --episodes 200 --seeds "$eval_seed" --eval-steps 1000 "${extra[@]}" \
        --trace "$out.tmp" > /dev/null && mv "$out.tmp" "$out"
    done
  done
done
