#!/usr/bin/env bash
# Fuzzes the shard reader with libFuzzer (clang, ASan, UBSan; every library instrumented) for
# SECONDS (default 60), starting from the golden shard. MUTATOR: structured (default: the
# structure-aware mutator of tests/fuzz/shard_mutator.h, which keeps frames and CRCs valid) or
# plain (libFuzzer's byte mutations). Crashes are written to build-fuzz/crashes/.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
mutator=${2:-structured}
case $mutator in
  structured) target=shard_reader_structured_fuzzer ;;
  plain) target=shard_reader_fuzzer ;;
  *) echo "fuzz-reader.sh: MUTATOR is structured or plain, not '$mutator'" >&2; exit 2 ;;
esac
command -v clang++ >/dev/null || { echo "fuzz-reader.sh: clang++ is needed (apt-get install clang)" >&2; exit 2; }
cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOCE_FUZZ=ON >/dev/null
cmake --build build-fuzz -j"$(nproc)" --target $target >/dev/null
mkdir -p build-fuzz/corpus-$mutator build-fuzz/crashes
cp data/golden/synthetic-v1.shard build-fuzz/corpus-$mutator/
build-fuzz/tests/fuzz/$target build-fuzz/corpus-$mutator -max_total_time="$seconds" \
  -artifact_prefix=build-fuzz/crashes/$mutator- -print_final_stats=1
