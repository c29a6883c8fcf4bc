#!/usr/bin/env bash
# One command, one run: the network core and PyTorch (with OpenBLAS) on the same
# computations, and the ratio of step rates at the same thread count and against
# PyTorch's best thread count.
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-20}
bash scripts/install-deps.sh bench
ours=$(build/bench/nn_bench --repeats "$repeats")
theirs=$(/usr/bin/python3 bench/nn_bench_torch.py "$repeats")
/usr/bin/python3 - "$ours" "$theirs" <<'PY'
import sys
def parse(text):
    return {(l.split()[0], int(l.split()[1])): (float(l.split()[2]), float(l.split()[3])) for l in text.splitlines() if l and not l.startswith("#")}
ours, theirs = parse(sys.argv[1]), parse(sys.argv[2])
peak = {t: max(v[1] for (n, tt), v in ours.items() if n.startswith("gemm") and tt == t) for t in (1, 2)}
print(f"measured single-precision GEMM peak (Eigen, these sizes): {peak[1]:.0f} GFLOP/s on 1 thread, {peak[2]:.0f} on 2")
print("GEMM (ours: one product per thread at once; torch: one product on all threads):")
for (name, t), (s, g) in sorted(ours.items()):
    if name.startswith("gemm"):
        print(f"  {name:20} {t} threads: ours {g:6.1f} GFLOP/s, torch {theirs[(name, t)][1]:6.1f} GFLOP/s")
print(f"{'computation':22} {'threads':>7} {'ours ms':>9} {'torch ms':>9} {'ours GFLOP/s':>13} {'% of peak':>10} {'vs torch':>9} {'vs torch best':>14}")
for (name, t), (s, g) in sorted(ours.items()):
    if name.startswith("gemm"):
        continue
    ts = theirs.get((name, t))
    best = min(v[0] for (n, tt), v in theirs.items() if n == name)
    print(f"{name:22} {t:7d} {s*1e3:9.3f} {ts[0]*1e3:9.3f} {g:13.1f} {100*g/peak[t]:9.0f}% {ts[0]/s:8.2f}x {best/s:13.2f}x")
PY
