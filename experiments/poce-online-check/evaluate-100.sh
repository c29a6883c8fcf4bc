#!/usr/bin/env bash
# Every finished run of the study on 100 unseen layouts (experiments/tools/evaluate-100.sh).
set -euo pipefail
cd "$(dirname "$0")/../.."
bash experiments/tools/evaluate-100.sh experiments/poce-online-check/runs
