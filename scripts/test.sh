#!/usr/bin/env bash
# Set up .venv (if needed), lint with ruff, and run the whole test suite. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
.venv/bin/ruff check .
exec .venv/bin/python -m pytest "$@"
