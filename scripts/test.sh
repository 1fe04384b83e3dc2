#!/usr/bin/env bash
# Install sheetfold with its test and sweep extras into .venv and run the default test
# suite (the slow physics runs are behind `-m slow`, see README).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/pip install --quiet --upgrade pip
.venv/bin/pip install --quiet -e '.[test,sweep]'
.venv/bin/python -m pytest "$@"
