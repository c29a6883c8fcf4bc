#!/usr/bin/env bash
# Issue 49's experiment: collects the trained-agent datasets where missing (experiments/trained-behaviour's
# recipe, datasets.sh there: the shipped agents, 100 episodes, seed 21, and the frontier), runs the sweep of grid.toml (141 runs,
# bf16, one thread each), evaluates every finished run's final policy and best.ckpt on 100 unseen
# layouts, and writes the tables, Fig. 2 per dataset and the 100000-update curve (report-length).
# The sweep resumes: re-run to continue.
set -euo pipefail
cd "$(dirname "$0")/../.."
study=experiments/trained-verdict
[ -x build/trainer/train ] || bash scripts/build.sh
source experiments/trained-behaviour/datasets.sh
for spec in PointGoal:0.8 PointGoal:0.4 CarGoal:0.8 AntVelocity:0.8; do
  [ -d data/trained-${spec/:/-phi} ] || behaviour_dataset trained ${spec%:*} ${spec#*:}
done
[ -d data/trained-PointGoal-frontier ] || frontier_dataset
build/tools/sweep --out $study/runs --grid-file $study/grid.toml --jobs "${JOBS:-2}" || true
bash experiments/tools/evaluate-100.sh $study/runs
/usr/bin/python3 $study/tables.py > $study/results.md
build/tools/report $study/runs/*/ --labels $study/grid.toml --out $study/report > /dev/null
build/tools/report $study/runs/*steps-100000*/ --labels $study/grid.toml --out $study/report-length > /dev/null
