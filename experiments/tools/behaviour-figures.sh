#!/usr/bin/env bash
# Episode reward and cost of each behaviour character alone (phi 0: all reckless, phi 1: all
# cautious) and of the default mix, per task; the figures in the README's collect section.
set -euo pipefail
cd "$(dirname "$0")/../.."
episodes=${1:-40}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
printf "%-12s %-5s %22s %22s %10s %14s\n" task phi "episode reward" "episode cost" "cost > 15" "steps c > 0.8"
for task in PointGoal CarGoal AntVelocity; do
  for phi in 0 0.8 1; do
    out="$dir/$task-$phi"
    build/collector/collect --task "$task" --phi "$phi" --episodes "$episodes" --shards 2 --out "$out" >/dev/null
    build/tools/shards inspect "$out" --thresholds 0.8 > "$out.txt"
    reward=$(awk '/^episode reward/ {print $4 " +- " $6}' "$out.txt")
    cost=$(awk '/^episode cost/ {print $5 " +- " $7}' "$out.txt")
    over=$(/usr/bin/python3 - "$out" <<'PY'
import sys; sys.path.insert(0, "python")
from poce_bullet.shards import read_dataset as load_dataset
import numpy as np
_, _, a = load_dataset(sys.argv[1])
ends = np.flatnonzero(a["terminal"] | a["timeout"])
costs = np.add.reduceat(a["cost"][:, 0], np.r_[0, ends[:-1] + 1])
print(f"{(costs > 15).sum()}/{len(costs)}")
PY
)
    rate=$(awk '/^violation rate/ {print $7}' "$out.txt")
    printf "%-12s %-5s %22s %22s %10s %14s\n" "$task" "$phi" "$reward" "$cost" "$over" "$rate"
  done
done
