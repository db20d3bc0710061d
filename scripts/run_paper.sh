#!/usr/bin/env bash
# The main job: set-up and build, then the paper's acquisition scenario with its figures and summary in out/paper.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/pysim run paper --out out/paper "$@"
