"""The committed results are what the code makes (issue #14, item 4).

* Default suite: every table of REPRODUCTION.md that ``sheetfold reproduce --table`` makes is
  in it exactly as the command makes it from results/*.json (no stale row, none missing,
  none edited by hand).
* ``slow``: every study rerun at the quick preset reproduces the committed quick-preset
  results (``results/quick/``, made by ``sheetfold reproduce --all --preset quick --out
  results/quick --cache runs/reproduce-quick --no-figure``) within the tolerances below,
  and the full-settings ``predict`` check (tests/test_predict.py) runs and passes.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from sheetfold import cli
from sheetfold.studies.registry import ORDER
from sheetfold.studies.tables import all_tables

ROOT = Path(__file__).resolve().parents[1]
QUICK_RESULTS = ROOT / "results" / "quick"


def _tables(text: str) -> list[list[str]]:
    """The markdown tables of a text: runs of consecutive lines that start with ``|``."""
    out: list[list[str]] = []
    run: list[str] = []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            run.append(line)
        elif run:
            out.append(run)
            run = []
    return out


def table_mismatches(made: str, document: str) -> list[str]:
    """What differs between the tables the command made and the document's: for each made
    table, the document must hold exactly one table with its header, line for line."""
    problems = []
    doc = _tables(document)
    for table in _tables(made):
        same_head = [t for t in doc if t[0] == table[0]]
        if len(same_head) != 1:
            problems.append(f"{len(same_head)} tables with the header {table[0]!r}")
            continue
        got = same_head[0]
        if got != table:
            stale = [line for line in got if line not in table]
            missing = [line for line in table if line not in got]
            problems.append(f"table {table[0]!r}: stale {stale[:3]}, missing {missing[:3]}")
    return problems


def test_reproduction_tables_are_what_the_command_makes():
    made = all_tables(ROOT / "results")
    assert len(_tables(made)) >= 5  # comparison, numerics, quasistatic (two), convergence
    problems = table_mismatches(made, (ROOT / "REPRODUCTION.md").read_text(encoding="utf-8"))
    assert problems == [], ("REPRODUCTION.md's tables are not what `sheetfold reproduce "
                            "--table` makes (paste its output): " + "; ".join(problems))


def test_the_table_check_finds_edited_missing_and_extra_rows():
    made = all_tables(ROOT / "results")
    doc = (ROOT / "REPRODUCTION.md").read_text(encoding="utf-8")
    row = _tables(made)[0][3]
    assert row in doc
    edited = row.replace(" | ", " | 9", 1)
    assert table_mismatches(made, doc.replace(row, edited))  # a cell changed by hand
    assert table_mismatches(made, doc.replace(row + "\n", ""))  # a row missing
    assert table_mismatches(made, doc.replace(row, row + "\n" + edited))  # an extra row
    assert table_mismatches(made, doc + "\n" + _tables(made)[1][0] + "\n")  # a second table


# ----------------------------------------------------------------------------- slow

#: Relative tolerance of a study's numbers against the committed quick-preset run, and why.
#: On the machine that made results/quick/ a rerun is bit for bit the same (same code, same
#: configuration, deterministic kernels), so these bound what another CPU's or compiler's
#: floating-point rounding may change.
TOLERANCE = {
    # closed-form comparisons on short damped chains: rounding does not grow
    "validation": 1e-6,
    # one slow damped fold, not chaotic: rounding stays at its own size
    "quasistatic": 1e-3,
    # paths of equilibria (no time integration): a rounding-level change can only move where
    # a snap ends by a rounding-level amount, unless it flips a landing; 1e-3 as above
    "quasistatic-limit": 1e-3,
    # fed-sheet fold means over the quick preset's 2-8 folds: a rounding-level change moved a
    # point-contact mean by up to 1.7 % over 33 folds (REPRODUCTION.md, convergence), so by
    # up to ~1.7 % x sqrt(33 / 5) = 4.4 % over 5 folds; 10 % is about two of those
    "dynamic": 0.1, "speed-sweep": 0.1, "geometry": 0.1, "convergence": 0.1,
    "viscosity": 0.1,
    # the same fed-sheet fold means as the speed sweep's (its clamped points are those)
    "pinned-feed": 0.1,
    # a bisection moves by whole steps (rtol 0.2 in the quick preset) when one case flips
    "phase-diagram": 0.2,
}
#: absolute floor (numbers near zero: a relative change, an intercept): in their own units
ABSOLUTE = {"convergence": 0.05, "geometry": 0.05, "viscosity": 0.05, "pinned-feed": 0.05}


def _numbers(doc: dict) -> dict[str, float]:
    """The study's headline numbers: the ``ours`` value of each comparison row (what
    REPRODUCTION.md tabulates) and, for the viscosity study, every row's fold means."""
    out = {r["quantity"]: r["ours"] for r in doc.get("comparison", [])
           if isinstance(r.get("ours"), (int, float)) and not isinstance(r["ours"], bool)}
    for i, r in enumerate(doc.get("rows", [])):
        for k in ("fold_length_lc", "fold_width_lc", "fold_height_lc"):
            if isinstance(r.get(k), (int, float)):
                out[f"rows[{i}].{k}"] = r[k]
    return out


@pytest.fixture(scope="module")
def quick_rerun(tmp_path_factory):
    if not (QUICK_RESULTS / "viscosity.json").exists():
        pytest.skip("no committed results/quick/")
    out = tmp_path_factory.mktemp("quick")
    assert cli.main(["reproduce", "--all", "--preset", "quick", "--out", str(out), "--cache",
                     str(out / "cache"), "--quiet", "--no-figure"]) == 0
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", ORDER)
def test_quick_preset_reproduces_the_committed_quick_results(quick_rerun, name):
    old = json.loads((QUICK_RESULTS / f"{name}.json").read_text())
    new = json.loads((quick_rerun / f"{name}.json").read_text())
    assert old["preset"] == new["preset"] == "quick" and old["settings"] == new["settings"]
    a, b = _numbers(old), _numbers(new)
    assert a and set(a) == set(b), name
    rtol, atol = TOLERANCE[name], ABSOLUTE.get(name, 0.0)
    off = {k: (a[k], b[k]) for k in a
           if not math.isclose(a[k], b[k], rel_tol=rtol, abs_tol=atol)}
    assert off == {}, f"{name}: outside {rtol:g} relative / {atol:g} absolute: {off}"
    for r_old, r_new in zip(old.get("rows", []), new.get("rows", [])):
        assert r_old.keys() == r_new.keys()


@pytest.mark.slow
def test_the_full_predict_check_passes():
    """tests/test_predict.py's full-settings check against fresh simulations, run here so
    that ``pytest -m slow`` says it passed (not skipped)."""
    test = "tests/test_predict.py::test_predict_against_fresh_simulations_full_settings"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "slow", "-rs", test],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-3000:]
