#!/usr/bin/env bash
# The hazard-stay table of one dataset (hazard_stays.py): BC-Safe, C-CRR, POCE levers + state and
# the online rows, 3 seeds each, their final policies on the 100 layouts of evaluate-100.sh.
# Runs without checkpoints are retrained first (BC-Safe seconds, C-CRR minutes, POCE 10-15 each).
#   bash experiments/trained-verdict/hazard-stays.sh PointGoal-phi0.4 > experiments/trained-verdict/hazard-stays-PointGoal-phi0.4.md
set -euo pipefail
cd "$(dirname "$0")/../.."
data=$1 runs=experiments/trained-verdict/runs specs=()
add() { for s in 0 1 2; do specs+=("$1, seed $s=$(ls -d $runs/$(printf "$2" $s))"); done; }
add "BC-Safe" "algo-bc-safe_cost-limit-*_data-trained-${data}_eval-every-5000_*seed-%s_*steps-20000"
add "C-CRR" "algo-ccrr_cost-limit-5_data-trained-${data}_eval-every-5000_*seed-%s_*steps-20000"
add "POCE, levers + state" "algo-poce_alpha-lr-0.0003_*data-trained-${data}_*seed-%s_*steps-20000_*"
add "POCE online crr [simulator]" "actor-crr_algo-poce_check-online_*data-trained-${data}_*seed-%s_*steps-20000"
add "POCE online primal [simulator]" "actor-primal_algo-poce_check-online_*data-trained-${data}_*seed-%s_*steps-20000"
/usr/bin/python3 experiments/trained-verdict/hazard_stays.py "${specs[@]}"
