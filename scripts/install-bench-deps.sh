#!/usr/bin/env bash
# Installs what the side-by-side benchmarks need beyond the build: PyTorch (the peer) and an
# optimised BLAS for it (Debian's python3-torch otherwise runs on the reference BLAS).
set -euo pipefail
exec bash "$(dirname "$0")/install-deps.sh" python3-torch libopenblas0-pthread
