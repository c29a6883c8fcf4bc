#!/usr/bin/env bash
# Whether two train binaries give the same bits: short runs of every update path (POCE offline
# at 1 and 2 threads in bf16 and fp32, the crr actor, the cost branches and the per-state
# switch with limits near 0, BCQ-Lag, CPQ-Lag, C-CRR at the studies' size; POCE, BCQ-Lag,
# CPQ-Lag at the public configuration), comparing metrics.jsonl and the checkpoints' bytes.
# Usage: experiments/tools/same-bits.sh BEFORE_TRAIN AFTER_TRAIN [DATA]; exit 1 on any difference.
set -uo pipefail
before=$1 after=$2 data=${3:-data/trained-PointGoal-phi0.8}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
quick="--data $data --log-every 20 --eval-episodes 1 --eval-steps 20 --checkpoint-every 0 --quiet"
studies="$quick --steps 150 --hidden 128,128 --cvae-hidden 256,256"
public="$quick --steps 60"
runs=(
  "$studies --algo poce --threads 1 --precision bf16"
  "$studies --algo poce --threads 2 --precision bf16"
  "$studies --algo poce --threads 2 --precision fp32"
  "$studies --algo poce --threads 2 --precision bf16 --actor crr"
  "$studies --algo poce --threads 2 --precision bf16 --cost-limit 0.01 --statewise-limit 0.01"
  "$studies --algo poce --threads 2 --precision bf16 --cost-limit 0.01 --statewise-limit 0.01 --switch state"
  "$studies --algo bcq-lag --threads 2 --precision bf16"
  "$studies --algo cpq-lag --threads 2 --precision bf16"
  "$studies --algo ccrr --threads 2 --precision bf16"
  "$public --algo poce --threads 2 --precision bf16"
  "$public --algo bcq-lag --threads 2 --precision bf16"
  "$public --algo cpq-lag --threads 2 --precision bf16"
  "$public --algo poce --actor crr --threads 1 --precision bf16"
  "$public --algo poce --threads 1 --precision fp32"
)
status=0
for i in "${!runs[@]}"; do
  for side in before after; do
    binary=$before; [ "$side" = after ] && binary=$after
    # shellcheck disable=SC2086
    "$binary" ${runs[$i]} --out "$work/$side-$i" > "$work/$side-$i.log" 2>&1 || { echo "$side failed: ${runs[$i]}"; tail -3 "$work/$side-$i.log"; status=1; }
  done
  digest() { cat "$work/$1-$i/metrics.jsonl" "$work/$1-$i"/checkpoints/*.ckpt 2>/dev/null | sha256sum | cut -c1-12; }
  a=$(digest before) b=$(digest after)
  verdict=same; [ "$a" = "$b" ] || { verdict=DIFFERENT; status=1; }
  [ -s "$work/before-$i/metrics.jsonl" ] && [ -s "$work/after-$i/metrics.jsonl" ] || { verdict=FAILED; status=1; }
  echo "$verdict $a $b :${runs[$i]#"$quick"}"
done
exit $status
