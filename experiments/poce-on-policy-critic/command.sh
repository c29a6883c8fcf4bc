#!/usr/bin/env bash
# Does the cost critic underrate the policy's own cost because the data lack the policy's own
# behaviour? Issue 17's 20000-update levers + --switch state runs on PointGoal phi 0.4 (seeds 0
# and 1): each policy's own rollouts (200 episodes of 1000 steps, sampled actions, layouts no
# dataset uses) recorded as a dataset, then the run continued on them for 5000 updates from its
# step-20000 checkpoint (--init-from) with the actor frozen (--actor-lr 1e-12): a Bellman fit
# of the fixed policy on its own data. Compare with experiments/poce-state-frozen-actor, the
# same 5000 updates on the original data. A second arm (MC_FIT=1) regresses the critics on the
# rollouts' own Monte-Carlo returns instead (no Bellman backup; --mc-pretrain-steps counts the
# source's 20000 updates too, as Adam's steps carry on): can
# the network tell the policy's states apart when told their returns? Needs the runs'
# checkpoints (experiments/issue17/runs/
# */checkpoints, not committed: `build/tools/sweep --index I` remakes them); SEEDS picks a share.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/tools/derived_run.sh
here=experiments/poce-on-policy-critic
for seed in ${SEEDS:-0 1}; do
  base=$(state_switch_run "$seed")
  data=data/on-policy-PointGoal-phi0.4-seed-$seed
  [ -f "$data/MANIFEST.pbtxt" ] || build/trainer/evaluate "$base" --which latest --episodes 200 --seeds 7000 --eval-steps 1000 --sample-actions \
      --record "$data" --force > /dev/null
  arms=("seed-$seed:")
  [ "${MC_FIT:-0}" = 1 ] && arms+=("mc-fit-seed-$seed:--mc-pretrain-steps 25000")
  for arm in "${arms[@]}"; do
    run=$here/runs/${arm%%:*}
    [ -f "$run/run.json" ] && grep -q '"complete": true' "$run/run.json" && continue
    if [ -f "$run/checkpoints/latest.ckpt" ]; then
      build/trainer/train --out "$run" --resume
    else
      # shellcheck disable=SC2086  # the arm's extra flags, split on purpose
      build/trainer/train --config "$base/config.txt" --init-from "$base" --data "$data" --out "$run" \
        --actor-lr 1e-12 --steps 5000 --eval-every 5000 --checkpoint-every 1000 ${arm#*:}
    fi
  done
done
