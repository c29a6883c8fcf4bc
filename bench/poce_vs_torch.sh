#!/usr/bin/env bash
# One full POCE update at the public configuration, here (fp32 and bf16) and in PyTorch (fp32
# and bf16 autocast), in one run, with the CPU model and the ISA oneDNN dispatches to.
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-5}
bash scripts/install-deps.sh bench
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p')"
build/bench/poce_update_bench --repeats "$repeats" --precision fp32,bf16 | tee "$tmp/ours"
/usr/bin/python3 bench/poce_update_torch.py "$repeats" | tee "$tmp/torch" |
  awk '{printf "PyTorch %s, %s threads: %.3f s per update, %.2f updates/s\n", $1, $2, $3, 1 / $3}'
# Ratios: the peer's time over ours, at the same precision and thread count.
awk 'NR == FNR { t[$1 " " $2] = $3; next }
     /^(fp32|bf16), threads/ { p = substr($1, 1, 4); n = $3 + 0; key = p " " n; if (key in t) printf "ratio %s, %d threads: PyTorch / ours = %.2fx\n", p, n, t[key] / $4 }' \
  "$tmp/torch" "$tmp/ours"
# Ours, fp32 over bf16: what the matrix engine buys at each thread count.
awk '/^(fp32|bf16), threads/ { t[substr($1, 1, 4) " " ($3 + 0)] = $4 }
     END { for (n = 1; n <= 2; ++n) if (("fp32 " n) in t && ("bf16 " n) in t) printf "ratio ours fp32 / ours bf16, %d threads: %.2fx\n", n, t["fp32 " n] / t["bf16 " n] }' "$tmp/ours"
