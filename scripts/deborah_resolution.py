"""The resolution and steadiness checks of the Deborah sweep (docs/rheology.md, "The
Deborah sweep"): for every case of a finished run of examples/sweeps/deborah.toml, its
l_f, w_f, h_f (in l_c) three ways:

* ``coarse k=3``: an earlier sweep's table (the cases.csv of the design before, at a
  coarser spacing, stopped when 3 successive folds agreed), given as OLD_CASES_CSV;
* ``fine k=3``: this sweep's run, its folds read as if it had stopped when 3 successive
  folds first agreed (the mean over those 3).  The run is deterministic and the frames fall
  at the same fed lengths (0.2 l_c apart in both designs), so this is what that criterion
  gives at the finer spacing;
* ``fine k=5``: this sweep's table (the run stopped when 5 folds agreed; the summary
  averages from the first 3 agreeing folds to the end, 5 folds or more).

fine k=3 against coarse k=3 is the change under the refinement alone; fine k=5 against
fine k=3 the change from the stricter criterion alone.

    python scripts/deborah_resolution.py SWEEP_DIR OLD_CASES_CSV

e.g. ``git show d7623f4:docs/rheology/deborah/cases.csv > /tmp/old.csv``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sheetfold.analysis.folds import folds_agree
from sheetfold.analysis.thresholds import GEOMETRY_KEYS

K_BEFORE = 3


def first_steady_mean(folds: list[dict], k: int, l_c: float) -> list[float] | None:
    """l_f, w_f, h_f / l_c averaged over the first k successive complete folds (index >= 1)
    that agree, as a run stopped by ``run.until = "steady"`` with ``steady_folds = k``
    would report them; None if no k folds agree."""
    usable = [f for f in folds if f.get("complete", True) and f["index"] >= 1]
    for j in range(len(usable) - k + 1):
        window = usable[j:j + k]
        if folds_agree(window):
            return [float(np.mean([f[key] for f in window])) / l_c for key in GEOMETRY_KEYS]
    return None


def _change(new: float, old: float) -> str:
    return f"{100 * (new / old - 1):+.1f}"


def main(sweep_dir: str, old_csv: str) -> None:
    new = pd.read_csv(Path(sweep_dir) / "cases.csv").sort_values(["froude", "relaxation_time"])
    old = pd.read_csv(old_csv).set_index(["froude", "relaxation_time"])
    cols = [k + "_lc" for k in GEOMETRY_KEYS]
    print("V0/sqrt(gH) | tau [s] | a0/l_c coarse, fine | coarse k=3 l_f, w_f, h_f | "
          "fine k=3 | change [%] | fine k=5 | change from k=3 [%]")
    for _, r in new.iterrows():
        summary = json.loads((Path(sweep_dir) / r.path / "summary.json").read_text())
        l_c = summary["derived"]["gravitobending_length"]
        fine3 = first_steady_mean(summary["folds"]["list"], K_BEFORE, l_c)
        o = old.loc[(r.froude, r.relaxation_time)]
        coarse = [o[c] for c in cols]
        fine5 = [r[c] for c in cols]
        if fine3 is None:
            print(f"| {r.froude:g} | {r.relaxation_time:g} | no 3 folds agree |")
            continue
        fmt = ", ".join
        print(f"| {r.froude:g} | {r.relaxation_time:g} | {o.spacing_lc:g}, {r.spacing_lc:g} | "
              f"{fmt(f'{v:.3f}' for v in coarse)} | {fmt(f'{v:.3f}' for v in fine3)} | "
              f"{fmt(_change(a, b) for a, b in zip(fine3, coarse))} | "
              f"{fmt(f'{v:.3f}' for v in fine5)} | "
              f"{fmt(_change(a, b) for a, b in zip(fine5, fine3))} |")


if __name__ == "__main__":
    main(*sys.argv[1:])
