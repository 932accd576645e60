#!/usr/bin/env bash
# Set up, check formatting and lint, then run the test suite: bash scripts/test.sh [extra pytest args]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check --quiet .
.venv/bin/ruff format --check --quiet .
.venv/bin/snakefmt --check --compact-diff Snakefile workflow/rules >/dev/null || {
  echo "snakefmt: run .venv/bin/snakefmt Snakefile workflow/rules" >&2
  exit 1
}
export MUJOCO_GL=${MUJOCO_GL:-egl}
exec .venv/bin/python -m pytest "$@"
