#!/usr/bin/env bash
# Fuzzes the readers with libFuzzer (clang, ASan, UBSan; every library instrumented):
#   bash scripts/fuzz.sh SECONDS [TARGET|all] [structured|plain|both]
# TARGET: shard_reader manifest import_npz import_hdf5 checkpoint config policy_file (default all).
# structured (default) mutates through each target's structure-aware mutator (tests/fuzz/),
# plain through libFuzzer's byte mutations, both runs the two side by side for a comparison.
# Every run starts from fresh seeds (tests/fuzz/fuzz_seeds.cc) and runs SECONDS on one core,
# nproc runs at a time; a table of inputs, edges (cov) and features (ft) ends the output, and
# the exit status is 1 when any run crashed, hung or leaked (its input: build-fuzz/crashes/).
set -euo pipefail
cd "$(dirname "$0")/.."
all_targets=(shard_reader manifest import_npz import_hdf5 checkpoint config policy_file)
seconds=${1:?usage: fuzz.sh SECONDS [TARGET|all] [structured|plain|both]}
which=${2:-all}
mode=${3:-structured}
case $mode in structured|plain) variants=("$mode") ;; both) variants=(plain structured) ;;
  *) echo "fuzz.sh: the mutator is structured, plain or both, not '$mode'" >&2; exit 2 ;; esac
if [ "$which" = all ]; then targets=("${all_targets[@]}")
elif [[ " ${all_targets[*]} " == *" $which "* ]]; then targets=("$which")
else echo "fuzz.sh: no target '$which' (one of: ${all_targets[*]}, or all)" >&2; exit 2; fi
command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ is needed (bash scripts/install-deps.sh test installs it)" >&2; exit 2; }

build=build-fuzz
binary() { if [ "$2" = structured ]; then echo "$1_structured_fuzzer"; else echo "$1_fuzzer"; fi; }  # TARGET VARIANT
binaries=(fuzz_seeds)
for t in "${targets[@]}"; do for v in "${variants[@]}"; do binaries+=("$(binary "$t" "$v")"); done; done
mkdir -p $build
{ cmake -S . -B $build -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOCE_FUZZ=ON &&
  cmake --build $build -j"$(nproc)" --target "${binaries[@]}"; } >$build/build.log 2>&1 ||
  { tail -40 $build/build.log >&2; echo "fuzz.sh: the build failed ($build/build.log)" >&2; exit 1; }
rm -rf $build/seeds $build/runs && mkdir -p $build/crashes $build/runs
ASAN_OPTIONS=detect_leaks=0 $build/tests/fuzz/fuzz_seeds $build/seeds >$build/seeds.log 2>&1 ||
  { cat $build/seeds.log >&2; exit 1; }

export LSAN_OPTIONS=suppressions=$PWD/tests/fuzz/lsan.supp
run_one() {  # TARGET VARIANT: one run, its log in build-fuzz/runs/TARGET-VARIANT.log
  local target=$1 variant=$2 name=$1-$2
  local binary=$build/tests/fuzz/$(binary "$1" "$2")
  mkdir -p $build/runs/$name
  cp $build/seeds/$target/* $build/runs/$name/
  # First every input that once failed (tests/fuzz/regressions/TARGET/), each run once.
  if compgen -G "tests/fuzz/regressions/$target/*" >/dev/null &&
     ! $binary tests/fuzz/regressions/$target/* >$build/runs/$name.log 2>&1; then echo 1 >$build/runs/$name.exit; return; fi
  # -timeout: an input that takes 10 s is a hang; each run is one process on one core.
  $binary $build/runs/$name -max_total_time="$seconds" -timeout=10 -seed=1 -print_final_stats=1 \
    -artifact_prefix=$build/crashes/$name- >$build/runs/$name.log 2>&1 && echo 0 >$build/runs/$name.exit ||
    echo $? >$build/runs/$name.exit
}

echo "fuzz.sh: ${#targets[@]} target(s) x ${variants[*]}, $seconds s each, $(nproc) at a time, on $(lscpu | sed -n 's/^Model name: *//p')" >&2
names=()
for t in "${targets[@]}"; do for v in "${variants[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$(nproc)" ]; do wait -n || true; done  # nproc runs at a time
  run_one "$t" "$v" &
  names+=("$t-$v")
done; done
wait

failed=0
printf '%-14s %-10s %12s %7s %8s %7s  %s\n' target mutator inputs edges features corpus result
for name in "${names[@]}"; do
  status=$(cat $build/runs/$name.exit)
  log=$build/runs/$name.log
  # The last status line ("#N DONE cov: E ft: F corp: C/..."), or the last one before a crash.
  read -r inputs edges features corpus < <(grep -a -E '^#[0-9]+' "$log" | tail -1 |
    sed -E 's/^#([0-9]+).* cov: ([0-9]+) ft: ([0-9]+) corp: ([0-9]+).*/\1 \2 \3 \4/') || true
  result=ok
  if [ $status -ne 0 ]; then result="FAILED (exit $status; $log)"; failed=1; fi
  printf '%-14s %-10s %12s %7s %8s %7s  %s\n' "${name%-*}" "${name##*-}" "${inputs:-?}" "${edges:-?}" \
    "${features:-?}" "${corpus:-?}" "$result"
done
exit $failed
