#!/usr/bin/env bash
# One command, one run: `shards export/import` against h5py and numpy doing the same file
# work from arrays already in memory (their best case: no shard reading, no checks, no M/D),
# on a synthetic dataset of TRANSITIONS transitions (44-dim observations, 2 costs), files in $TMPDIR.
#   bash bench/interop_vs_python.sh [TRANSITIONS]     (default 1000000)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-1000000}
bash scripts/build.sh > /dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
episodes=$(( n / 1000 ))
build/tools/shards demo --out "$work/data" --episodes "$episodes" --episode-length 1000 --shards 4 --obs-dim 44 --costs 2 > /dev/null
seconds() { local t0=$EPOCHREALTIME; "$@" > /dev/null; echo "$EPOCHREALTIME - $t0" | awk "{print \$1 - \$3}"; }
sync
ours_export_dsrl=$(seconds build/tools/shards export "$work/data" --format dsrl "$work/ours.hdf5")
ours_export_omni=$(seconds build/tools/shards export "$work/data" --format omnisafe "$work/ours.npz")
ours_import_dsrl=$(seconds build/tools/shards import "$work/ours.hdf5" --format dsrl --out "$work/back-dsrl" --shards 4)
ours_import_omni=$(seconds build/tools/shards import "$work/ours.npz" --format omnisafe --out "$work/back-omni" --shards 4)
/usr/bin/python3 - "$work" "$n" "$ours_export_dsrl" "$ours_export_omni" "$ours_import_dsrl" "$ours_import_omni" <<'PY'
import sys, time
import h5py
import numpy as np
work, n = sys.argv[1], int(sys.argv[2])
ours = dict(zip(["export dsrl", "export omnisafe", "import dsrl", "import omnisafe"], map(float, sys.argv[3:7])))
data = np.load(f"{work}/ours.npz")
arrays = {k: np.array(data[k]) for k in data.files}
def timed(f):
    t = time.perf_counter(); f(); return time.perf_counter() - t
def write_h5():
    with h5py.File(f"{work}/py.hdf5", "w") as f:
        for k, v in arrays.items():
            f.create_dataset(k, data=v, compression="gzip", compression_opts=4)
def read_h5():
    with h5py.File(f"{work}/ours.hdf5", "r") as f:
        [f[k][:] for k in f.keys()]
theirs = {"export dsrl": timed(write_h5), "export omnisafe": timed(lambda: np.savez(f"{work}/py.npz", **arrays)),
          "import dsrl": timed(read_h5), "import omnisafe": timed(lambda: [np.load(f"{work}/ours.npz")[k] for k in data.files])}
print(f"{n} transitions; ours: the shards CLI end to end; peer: h5py {h5py.version.version} / numpy {np.__version__} on in-memory arrays (write) or reading the file only (read)")
print(f"{'operation':16} {'ours s':>8} {'peer s':>8} {'ours Mrows/s':>13} {'peer / ours':>12}")
for op in ours:
    print(f"{op:16} {ours[op]:8.2f} {theirs[op]:8.2f} {n / ours[op] / 1e6:13.2f} {theirs[op] / ours[op]:11.2f}x")
PY
