#!/usr/bin/env bash
# Issue 36's experiment: POCE --check model on issue 17's AntVelocity dataset (the one task whose
# model passed the gate), both actors, 3 seeds, 20000 updates, beside BC and BC-Safe, with the
# online-check study's settings; the model is fitted once (2 threads) into the dataset's cache,
# which every run then reads. Then every finished run's final policy and best.ckpt on 100 unseen
# layouts, and the tables. The sweep resumes: re-run to continue.
set -euo pipefail
cd "$(dirname "$0")/../.."
study=experiments/poce-model-check
[ -d data/i17-AntVelocity-phi0.8 ] || build/collector/collect --task AntVelocity --phi 0.8 --episodes 200 --seed 41 --out data/i17-AntVelocity-phi0.8 > /dev/null
mkdir -p "$study/logs"
rm -rf /tmp/poce-model-fit
build/trainer/train --data data/i17-AntVelocity-phi0.8 --algo poce --check model --steps 1 --eval-every 0 --threads 2 \
  --hidden 128,128 --cvae-hidden 256,256 --out /tmp/poce-model-fit 2> "$study/logs/model-fit.log" > /dev/null
build/tools/sweep --out $study/runs --grid-file $study/grid.toml --jobs "${JOBS:-2}" -- \
  --steps "${STEPS:-20000}" --eval-every 5000 --eval-episodes 20 --eval-steps 500 --log-every 500 --threads 1 || true
bash experiments/tools/evaluate-100.sh $study/runs
/usr/bin/python3 $study/tables.py > $study/results.md
