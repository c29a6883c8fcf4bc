#!/usr/bin/env bash
# Issue 37's grid of 12 short runs, run twice from the same grid file: with `sweep --jobs 2` on
# this machine, and as one array job (`sweep --slurm --report`) on a single-node Slurm cluster
# started here (scripts/local-slurm.sh, this machine's CPUs); both wall times, each run's files
# compared byte for byte, and the two reports' tables compared. Needs root (the daemons).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/slurm-grid
build/collector/collect --phi 0.6 --episodes 40 --shards 2 --seed 0 --out data/slurm-grid-PointGoal-phi0.6 > /dev/null
work=$(mktemp -d)
conf=$(bash scripts/local-slurm.sh start "$work/cluster")
export SLURM_CONF=$conf
trap 'bash scripts/local-slurm.sh stop "$work/cluster"; rm -rf "$work"' EXIT
now() { date +%s.%N; }

t0=$(now)
build/tools/sweep --out "$work/local" --grid-file $here/grid.toml --jobs 2 2> "$work/local.log"
t1=$(now)
build/tools/sweep --out "$work/slurm" --grid-file $here/grid.toml --slurm --report "$work/slurm-report" > /dev/null 2> "$work/slurm.log"
until [ -s "$work/slurm-report/table.md" ]; do sleep 0.2; done
t2=$(now)
build/tools/sweep --out "$work/slurm" --grid-file $here/grid.toml --status > "$work/status.txt"
runs=(); for d in "$work"/local/*/; do [ -s "$d/metrics.jsonl" ] && runs+=("$d"); done
build/tools/report --out "$work/local-report" --labels $here/grid.toml "${runs[@]}" > /dev/null

same=0 differ=0
for d in "${runs[@]}"; do
  name=$(basename "$d")
  if cmp -s "$d/metrics.jsonl" "$work/slurm/$name/metrics.jsonl" && cmp -s "$d/run.json" "$work/slurm/$name/run.json" &&
     cmp -s "$d/checkpoints/latest.ckpt" "$work/slurm/$name/checkpoints/latest.ckpt"; then same=$((same + 1)); else differ=$((differ + 1)); fi
done
tables=differ; cmp -s "$work/local-report/table.md" "$work/slurm-report/table.md" && tables=identical
{
  echo "Measured $(date -u +%F) on $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; Slurm $(sinfo --version | cut -d' ' -f2) (one node, $(nproc) CPUs)."
  echo
  echo "| how | runs | wall time (s) |"
  echo "| --- | ---: | ---: |"
  printf '| `sweep --jobs 2` | %d | %.1f |\n' "${#runs[@]}" "$(/usr/bin/python3 -c "print($t1 - $t0)")"
  printf '| `sweep --slurm --report` (submission to the report job'"'"'s table) | %d | %.1f |\n' "${#runs[@]}" "$(/usr/bin/python3 -c "print($t2 - $t1)")"
  echo
  echo "Runs whose metrics.jsonl, run.json and latest.ckpt are byte-identical in both: $same of $((same + differ)); the two reports' tables: $tables."
  echo
  echo '`sweep --status` after the array job:'
  echo
  echo '```'
  cat "$work/status.txt" | sed "s#$work#WORK#g"
  echo '```'
  echo
  echo "The report job's table:"
  echo
  cat "$work/slurm-report/table.md"
} > $here/results.md
cat $here/results.md
