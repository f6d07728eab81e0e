#!/usr/bin/env bash
# Set up .venv (if needed) and run the ARAP Morph demo. Extra arguments go to the demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
exec .venv/bin/python scripts/demo.py "$@"
