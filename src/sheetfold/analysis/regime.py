"""The laying regime of a run: folding, irregular folding, or no folds after the start-up.

A regime map (docs/ground.md, "The belt's regime map") needs one label per case, defined
from measured quantities with stated thresholds so that a reader can check every label.
It is decided by the touchdowns (the kernel's log) and the folds between them (the fold
tracker's list), after the start-up (the folds of index < ``STARTUP_FOLDS``, the start-up
the laid-pattern analysis leaves out):

* ``"no folds"``: no touchdown over the last ``QUIET_LC`` l_c fed (about four of the
  paper's floor folds): the sheet is laid without folding, on a belt as fast as the feed
  in one flat layer.  Checked first: the sheet may lift off and land again a few times
  before it settles (folds of 0.6 to 10 l_c at U = V0, V0 = 0.5 sqrt(gH)), which is not
  folding;
* ``"too few folds"``: fewer than ``MIN_FOLDS`` complete folds after the start-up, too
  few to judge their regularity;

otherwise the later folds are judged, the later half of those after the start-up (at
least ``MIN_FOLDS``, and for a period p at least p + ``MIN_REPEATS``): the start-up's
transient can outlast its three folds (at V0 = 1.5 sqrt(gH) on the floor the next four
folds still vary by a factor of 6, the later ones lie within 2.8 to 3.3 l_c), and the
regime is what the laying settles to:

* ``"folding"``: the fold lengths repeat with a period of p = 1 to ``MAX_PERIOD`` folds:
  the rms of l_{j+p} - l_j over the judged folds is at most ``MAX_REPEAT_ERROR`` of their
  mean, over at least ``MIN_REPEATS`` pairs (the smallest such p is ``fold_period``).
  A period, not a single length: on a belt successive touchdowns may alternate long and
  short folds (the lapping line of examples/belt.toml repeats every four), which is
  periodic folding;
* ``"irregular"``: at least ``MIN_FOLDS``, and no such period (folds of varying length).

The judged folds' mean length and plain coefficient of variation (std / mean, ddof 1) are
reported too, except for "no folds" (the touchdowns before the quiet stretch are lift-offs,
not folds: those three entries are None).

The summary's ``regime`` entry holds these inputs with the label, so a table can relabel
a finished run with :func:`label` (the sweep's rows do) without rerunning it.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .laid_pattern import SKIP_FOLDS

#: the start-up's folds, left out (those the laid pattern leaves out)
STARTUP_FOLDS = SKIP_FOLDS
#: complete folds after the start-up needed to judge regularity
MIN_FOLDS = 3
#: the longest period looked for, in folds (the laid pattern's longest, in touchdowns)
MAX_PERIOD = 4
#: pairs l_j, l_{j+p} needed to call the folds periodic with period p
MIN_REPEATS = 2
#: the largest rms of l_{j+p} - l_j, relative to the mean fold length, of periodic folding
#: (folds of independent scatter with a CV c give c sqrt(2): c ~ 7 %)
MAX_REPEAT_ERROR = 0.1
#: no touchdown over this much sheet fed last [l_c]: no folds
QUIET_LC = 30.0
#: the labels, in the order of a map's legend
REGIMES = ("folding", "irregular", "too few folds", "no folds")


def judged(lengths: np.ndarray, at_least: int = MIN_FOLDS) -> np.ndarray:
    """The later half of the folds after the start-up, at least ``at_least`` of them (all
    if there are fewer)."""
    keep = max(at_least, -(-len(lengths) // 2))
    return lengths[-keep:] if len(lengths) > keep else lengths


def repeat_errors(lengths: np.ndarray) -> dict[int, float]:
    """rms(l_{j+p} - l_j) / mean(l) over the judged folds (at least p + ``MIN_REPEATS``),
    for each period p = 1 to ``MAX_PERIOD`` that has ``MIN_REPEATS`` pairs."""
    out = {}
    for p in range(1, MAX_PERIOD + 1):
        window = judged(lengths, p + MIN_REPEATS)
        if len(window) - p >= MIN_REPEATS:
            out[p] = float(np.sqrt(np.mean((window[p:] - window[:-p]) ** 2)) / window.mean())
    return out


def classify(fold_lengths_lc: Sequence[float], fed_since_touchdown_lc: float
             ) -> dict[str, Any]:
    """The regime of the complete folds after the start-up, given their lengths and the
    sheet fed since the last touchdown [l_c]: ``regime``, ``folds_after_startup``,
    ``folds_judged`` (the later ones, :func:`judged`) and, except for "no folds", their
    ``fold_length_mean_lc`` (None if there are none), ``repeat_error`` (at the period
    found, else the smallest over the periods tried; None if none could be tried) and
    ``fold_length_cv`` (None below two folds); ``fold_period`` (folds; None unless
    folding)."""
    lengths = np.asarray(fold_lengths_lc, dtype=float)
    if lengths.ndim != 1 or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"fold lengths must be finite and > 0, got {fold_lengths_lc!r}")
    if not (np.isfinite(fed_since_touchdown_lc) and fed_since_touchdown_lc >= 0):
        raise ValueError("sheet fed since the last touchdown must be finite and >= 0, got "
                         f"{fed_since_touchdown_lc!r}")
    n = len(lengths)
    errors = repeat_errors(lengths) if n else {}
    lengths = judged(lengths)
    cv = float(lengths.std(ddof=1) / lengths.mean()) if len(lengths) >= 2 else None
    periodic = [p for p, e in errors.items() if e <= MAX_REPEAT_ERROR]
    period = periodic[0] if periodic else None
    error = errors[period] if period else (min(errors.values()) if errors else None)
    out = {"folds_after_startup": n, "folds_judged": len(lengths), "fold_period": None}
    if fed_since_touchdown_lc >= QUIET_LC:  # what landed before is not folds
        return {"regime": "no folds", **out, "fold_length_mean_lc": None,
                "repeat_error": None, "fold_length_cv": None}
    if n < MIN_FOLDS:
        regime = "too few folds"
    elif period is not None:
        regime, out["fold_period"] = "folding", period
    else:
        regime = "irregular"
    mean = float(lengths.mean()) if n else None
    return {"regime": regime, **out, "fold_length_mean_lc": mean, "repeat_error": error,
            "fold_length_cv": cv}


def label(entry: dict[str, Any]) -> dict[str, Any]:
    """:func:`classify` of a ``summary.json`` ``regime`` entry's inputs (today's thresholds)."""
    return classify(entry["fold_lengths_lc"], entry["fed_since_touchdown_lc"])


def after_startup(folds: Sequence[dict[str, Any]]) -> list[float]:
    """The lengths [l_c] of the complete folds of index >= ``STARTUP_FOLDS``."""
    return [float(f["fold_length_lc"]) for n, f in enumerate(folds)
            if f.get("index", n) >= STARTUP_FOLDS and f.get("complete", True)]


def touchdown_times(summary: dict[str, Any]) -> list[float]:
    """The run's touchdown times [s]: with self-contact those the fold analysis found on
    the ground or the laid sheet (``folds.pile``), else the kernel's log (ground only)."""
    folds = summary.get("folds") or {}
    return list((folds.get("pile") or folds).get("touchdown_times") or [])


def fed_since_touchdown(summary: dict[str, Any]) -> float:
    """Sheet fed [l_c] from the last touchdown (the start, if none) to the run's end."""
    from ..config import from_saved
    from ..feeding import fed_length_at

    problem = from_saved(summary["parameters"])
    times = touchdown_times(summary) or [0.0]
    end = summary["stats"]["simulated_seconds"]
    return (fed_length_at(problem, end) - fed_length_at(problem, times[-1])) / \
        problem.derived.gravitobending_length


def longest_gap(summary: dict[str, Any]) -> float | None:
    """The most sheet fed [l_c] between two successive touchdowns after the start-up's
    (touchdowns ``STARTUP_FOLDS`` on); None with fewer than two of them.

    On a belt slower than the feed, sheet (1 - U / V0) per length fed has no belt to lie
    on: this gap times (1 - U / V0) is the excess length stored before a fold takes it up
    (docs/ground.md, "The belt's regime map")."""
    from ..config import from_saved
    from ..feeding import fed_length_at

    times = touchdown_times(summary)[STARTUP_FOLDS:]
    if len(times) < 2:
        return None
    problem = from_saved(summary["parameters"])
    fed = np.array([fed_length_at(problem, t) for t in times])
    return float(np.diff(fed).max() / problem.derived.gravitobending_length)


def of_run(folds: Sequence[dict[str, Any]], summary: dict[str, Any]) -> dict[str, Any]:
    """The ``summary.json`` entry ``regime``: the label, its inputs, the longest gap
    between touchdowns (:func:`longest_gap`) and the thresholds."""
    lengths, quiet = after_startup(folds), fed_since_touchdown(summary)
    return {**classify(lengths, quiet), "longest_gap_lc": longest_gap(summary),
            "fold_lengths_lc": lengths, "fed_since_touchdown_lc": quiet,
            "startup_folds": STARTUP_FOLDS, "min_folds": MIN_FOLDS, "max_period": MAX_PERIOD,
            "min_repeats": MIN_REPEATS, "max_repeat_error": MAX_REPEAT_ERROR,
            "quiet_lc": QUIET_LC}
