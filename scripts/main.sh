#!/usr/bin/env bash
# Install sheetfold into .venv and run the main job: the paper's dynamic case
# (H = 9 l_c, V0 = 0.5 sqrt(gH), mu/mu_* = 2) until its folds are steady, with its figure,
# animation and fold metrics.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/pip install --quiet --upgrade pip
.venv/bin/pip install --quiet -e .
out=${1:-runs/steady}
.venv/bin/sheetfold run examples/steady.toml --out "$out"
.venv/bin/sheetfold plot "$out"
.venv/bin/sheetfold animate "$out"
.venv/bin/python -c '
import json, sys
s = json.load(open(sys.argv[1]))["steady"]
if s["reached"]:
    print("steady folds (%d): l_f = %.2f l_c, w_f = %.2f l_c, h_f = %.2f l_c, %s contact" % (
        s["n_folds"], s["fold_length_lc"], s["fold_width_lc"], s["fold_height_lc"], s["morphology"]))
else:
    print("the folds did not become steady within the fed length")
' "$out/summary.json"
echo "figure: $out/snapshots.png  animation: $out/folding.mp4  metrics: $out/summary.json"
