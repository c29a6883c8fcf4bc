#!/usr/bin/env bash
# Issue 17's levers, one at a time on top of the best-measured combination, one seed, 6000
# updates each at 2 threads (maxcum-k2 and maxcum-k4 at 1 thread) (about 4 minutes a run on 2 cores, AMD EPYC), then the table.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=experiments/poce-lever-diagnostics-6000/runs
build/collector/collect --task PointGoal --phi 0.8 --episodes 200 --seed 31 --out data/diag-PointGoal-phi0.8 > /dev/null
levers="--reward-scale auto --tau 0.05 --per-step-threshold --cost-twin mean --check-aggregation mean --no-entropy-in-target"
run() {
  local name=$1; shift
  build/trainer/train --data data/diag-PointGoal-phi0.8 --steps 6000 --eval-every 1500 --eval-episodes 20 --eval-steps 500 \
    --hidden 128,128 --cvae-hidden 256,256 --threads "${threads:-2}" --seed 0 --log-every 500 --cost-limit 5 --statewise-limit 0.8 \
    $levers "$@" --out "$out/$name" --force > /dev/null
  rm -rf "$out/$name/checkpoints"
}
run base --alpha-lr 3e-4
run nextmax --alpha-lr 3e-4 --cost-next-action max
run nextmaxcum --alpha-lr 3e-4 --cost-next-action max-cumulative
run crr --alpha-lr 3e-4 --actor crr
run crr-maxcum --alpha-lr 3e-4 --actor crr --cost-next-action max-cumulative
threads=1 run maxcum-k2 --alpha-lr 3e-4 --cost-next-action max-cumulative --cost-next-samples 2
threads=1 run maxcum-k4 --alpha-lr 3e-4 --cost-next-action max-cumulative --cost-next-samples 4
run hard100 --alpha-lr 3e-4 --target-update-every 100
run alpha0 --alpha 0
run cqlgap1 --alpha-lr 3e-4 --cql-target-gap 1
run calql --alpha-lr 3e-4 --calql
run pretrain --alpha-lr 3e-4 --mc-pretrain-steps 1000
/usr/bin/python3 experiments/poce-lever-diagnostics-6000/table.py "$out" base="the levers: scale, tau 0.05, per-step, twin mean, check mean, learnt alpha, no entropy in target" \
  nextmax="... --cost-next-action max" nextmaxcum="... --cost-next-action max-cumulative" crr="... --actor crr" \
  maxcum-k2="... --cost-next-action max-cumulative --cost-next-samples 2" maxcum-k4="... --cost-next-action max-cumulative --cost-next-samples 4" \
  crr-maxcum="... --actor crr --cost-next-action max-cumulative" hard100="... --target-update-every 100" \
  alpha0="... --alpha 0 (Eq. 8 actor, no entropy)" cqlgap1="... --cql-target-gap 1" calql="... --calql" \
  pretrain="... --mc-pretrain-steps 1000" > experiments/poce-lever-diagnostics-6000/table.md
