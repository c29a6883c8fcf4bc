#!/usr/bin/env bash
# Regenerates every committed study table that committed files (and datasets collected again
# from their seeds) can make, into a temporary directory, and compares each with the committed
# one byte for byte; exit 1 if any differs. Tables that read uncommitted traces, records or
# checkpoints are listed, not checked. About 2 minutes on 2 cores (most of it collecting).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
py=/usr/bin/python3
failed=0
check() {  # check COMMITTED_FILE COMMAND...: runs COMMAND, its stdout against COMMITTED_FILE
  local committed=$1 made=$out/$(echo "$1" | tr / _)
  shift
  "$@" > "$made" 2> "$made.err" || { echo "FAILED to run: $committed (see below)"; cat "$made.err"; failed=1; return; }
  if cmp -s "$made" "$committed"; then echo "same   $committed"; else echo "DIFF   $committed"; failed=1; fi
}

# The datasets the tables read the behaviour's own episodes from (collection is bit-for-bit).
for phi in 0.8 0.4; do
  build/collector/collect --phi $phi --episodes 200 --shards 4 --seed 11 --out data/exp-PointGoal-phi$phi > /dev/null
done
for task in PointGoal CarGoal AntVelocity; do
  for phi in 1.0 0.8; do
    build/collector/collect --task $task --phi $phi --episodes 100 --shards 2 --seed 21 --out data/fidelity-$task-phi$phi > /dev/null
  done
done

check experiments/bc-fidelity/results.md $py experiments/bc-fidelity/table.py experiments/bc-fidelity 3000 PointGoal CarGoal AntVelocity
pvb() {  # pvb STUDY STEPS PHI EXTRA_ARGS ALGO...
  local study=$1 steps=$2 phi=$3 extra=$4
  shift 4
  EXTRA_ARGS="$extra" check experiments/$study/results.md $py experiments/tools/poce_vs_bc_table.py experiments/$study "$steps" "$phi" \
    data/exp-PointGoal-phi$phi "$@"
}
pvb poce-vs-bc-3000 3000 0.8 "" poce bc bc-safe
pvb poce-vs-bc-3000-bf16 3000 0.8 "--precision bf16" poce bc bc-safe
pvb poce-vs-bc-alpha0-costmax-6000 6000 0.8 "--alpha 0 --cost-twin max" poce bc bc-safe
pvb poce-vs-bc-phi0.4-alpha0-costmax-6000 6000 0.4 "--alpha 0 --cost-twin max" poce bc bc-safe
pvb poce-phi0.4-alpha0-costmax-perstep-6000 6000 0.4 "--alpha 0 --cost-twin max --per-step-threshold" poce
pvb poce-phi0.4-alpha0-costmax-perstep-q90-6000 6000 0.4 "--alpha 0 --cost-twin max --per-step-threshold --check-aggregation quantile" poce

for study in poce-on-policy-critic poce-state-calql-10000 poce-state-check-scale poce-state-cloning-check-scale poce-state-cost-floor \
             poce-state-cost-lambda-10000 poce-state-frozen-actor poce-state-switch-6000 poce-max-cumulative-6000; do
  check experiments/$study/table.md $py experiments/$study/table.py
done
check experiments/poce-online-check/results.md $py experiments/poce-online-check/tables.py
for data in PointGoal-phi0.8 PointGoal-phi0.4 CarGoal-phi0.8 AntVelocity-phi0.8; do
  check experiments/issue17/same-step-$data.md $py experiments/issue17/same-step.py "i17-$data"
done
check experiments/issue17/summary-20000.md $py experiments/issue17/same-step.py --summary 20000
lever_rows=(base="the levers: scale, tau 0.05, per-step, twin mean, check mean, learnt alpha, no entropy in target"
  nextmax="... --cost-next-action max" nextmaxcum="... --cost-next-action max-cumulative" crr="... --actor crr"
  maxcum-k2="... --cost-next-action max-cumulative --cost-next-samples 2" maxcum-k4="... --cost-next-action max-cumulative --cost-next-samples 4"
  crr-maxcum="... --actor crr --cost-next-action max-cumulative" hard100="... --target-update-every 100"
  alpha0="... --alpha 0 (Eq. 8 actor, no entropy)" cqlgap1="... --cql-target-gap 1" calql="... --calql"
  pretrain="... --mc-pretrain-steps 1000")
check experiments/poce-lever-diagnostics-6000/table.md $py experiments/poce-lever-diagnostics-6000/table.py \
  experiments/poce-lever-diagnostics-6000/runs "${lever_rows[@]}"

report_table() {  # report_table REPORT_DIR RUNS_DIR [report flags]: its table.md
  local dir=$1 runs=$2
  shift 2
  build/tools/report "$runs"/algo-*/ "$@" --out "$out/report" > /dev/null 2>&1
  cat "$out/report/table.md"
}
check experiments/issue17/report/table.md report_table experiments/issue17/report experiments/issue17/runs --labels experiments/issue17/grid.toml
for study in poce-learnt-alpha-6000 poce-levers-3000 poce-max-cumulative-6000 poce-state-switch-6000; do
  check experiments/$study/report/table.md report_table experiments/$study/report experiments/$study/runs
done
check experiments/poce-state-switch-6000/report-phi0.4/table.md report_table x experiments/poce-state-switch-6000/runs-phi0.4
check experiments/reproduce-quick/report/table.md report_table x experiments/reproduce-quick/runs
fp32_runs() {
  build/tools/report $(grep -l '^precision="fp32"' experiments/issue17/runs/algo-*/config.txt | xargs -n1 dirname) \
    --labels experiments/issue17/grid.toml --out "$out/report-fp32" > /dev/null 2>&1
  cat "$out/report-fp32/table.md"
}
check experiments/issue17/report-fp32/table.md fp32_runs
check experiments/model-validation/results.md $py experiments/model-validation/tables.py

echo "not checked (they read traces, records or checkpoints that are not committed; each study's command remakes them):"
echo "  experiments/poce-state-cost-cloning/table.md experiments/poce-state-safe-cloning/table.md experiments/poce-state-coverage/table.md"
echo "  experiments/poce-on-policy-critic/traces.md experiments/poce-critic-inputs/table.md"
echo "  experiments/report/table.md (written by an early version of report, kept as that version's sample)"
exit $failed
