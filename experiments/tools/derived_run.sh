# Sourced by the experiments that start from an existing run or vary one setting of its config.
# derived_run HERE NAME BASE_CONFIG SED_EXPRESSION LINE: writes HERE/configs/NAME.txt, the file
# BASE_CONFIG edited by SED_EXPRESSION, checks that it has the line LINE, and unless
# HERE/runs/NAME is complete trains it in the background (resuming; stderr in HERE/runs/NAME.log).
derived_run() {
  local here=$1 name=$2 base=$3 expression=$4 line=$5
  mkdir -p "$here/configs" "$here/runs"
  sed "$expression" "$base" > "$here/configs/$name.txt"
  grep -qxF "$line" "$here/configs/$name.txt" || { echo "derived_run: $here/configs/$name.txt lacks the line $line" >&2; return 1; }
  [ -f "$here/runs/$name/run.json" ] && grep -q '"complete": true' "$here/runs/$name/run.json" && return 0
  local resume=()  # --resume continues a run that exists, and only that
  [ -f "$here/runs/$name/config.txt" ] && resume=(--resume)
  build/trainer/train --config "$here/configs/$name.txt" --out "$here/runs/$name" "${resume[@]}" > /dev/null 2> "$here/runs/$name.log" &
}

# state_switch_run SEED: issue 17's levers + --switch state run on PointGoal phi 0.4 for SEED, the
# control the poce-state-* and poce-on-policy-critic experiments start from.
# Named by path, not found by a glob (experiments/README.md lists what each study reads).
state_switch_run() {
  echo "experiments/issue17/runs/algo-poce_alpha-lr-0.0003_cost-twin-mean_data-i17-PointGoal-phi0.4_entropy-in-target-false_per-step-threshold-true_reward-scale-auto_seed-$1_statewise-limit-0.8_switch-state_tau-0.05"
}
