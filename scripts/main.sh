#!/usr/bin/env bash
# Install sheetfold into .venv and run the main job: the paper's dynamic case
# (H = 9 l_c, V0 = 0.5 sqrt(gH), mu/mu_* = 2) with its figure, animation and fold metrics.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/pip install --quiet --upgrade pip
.venv/bin/pip install --quiet -e .
out=${1:-runs/dynamic}
.venv/bin/sheetfold run examples/dynamic.toml --out "$out"
.venv/bin/sheetfold plot "$out"
.venv/bin/sheetfold animate "$out"
echo "figure: $out/snapshots.png  animation: $out/folding.mp4  metrics: $out/summary.json"
