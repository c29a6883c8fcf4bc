#!/usr/bin/env bash
# Fuzzes the shard reader with libFuzzer (clang, ASan, UBSan) for SECONDS (default 60),
# starting from the golden shard. Crashes are written to build-fuzz/crashes/.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
command -v clang++ >/dev/null || { echo "fuzz-reader.sh: clang++ is needed (apt-get install clang)" >&2; exit 2; }
cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOCE_FUZZ=ON >/dev/null
cmake --build build-fuzz -j"$(nproc)" --target shard_reader_fuzzer >/dev/null
mkdir -p build-fuzz/corpus build-fuzz/crashes
cp data/golden/synthetic-v1.shard build-fuzz/corpus/
build-fuzz/tests/fuzz/shard_reader_fuzzer build-fuzz/corpus -max_total_time="$seconds" \
  -artifact_prefix=build-fuzz/crashes/ -print_final_stats=1
