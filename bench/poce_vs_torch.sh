#!/usr/bin/env bash
# One full POCE update at the public configuration, here and in PyTorch, in one run.
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-5}
bash scripts/install-bench-deps.sh
build/bench/poce_update_bench --repeats "$repeats"
/usr/bin/python3 bench/poce_update_torch.py "$repeats" |
  awk '{printf "PyTorch, %s threads: %.3f s per update, %.2f updates/s\n", $1, $2, 1 / $2}'
