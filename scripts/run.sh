#!/usr/bin/env bash
# Set up, then run the whole pipeline on the default profile: bash scripts/run.sh [extra snakemake args]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/snakemake --cores "${CORES:-2}" all "$@"
