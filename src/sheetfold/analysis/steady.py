"""Steady state: when successive folds agree, and the steady values of ``summary.json``."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .thresholds import GEOMETRY_KEYS, STEADY_K, STEADY_TOL


def _value(fold: Any, key: str) -> float:
    v = fold[key] if isinstance(fold, dict) else getattr(fold, key)
    return float(v)


def folds_agree(folds: Sequence[Any], tol: float = STEADY_TOL,
                keys: Sequence[str] = GEOMETRY_KEYS) -> bool:
    """Whether every fold's value of each key is within ``tol`` (relative) of their mean."""
    if len(folds) == 0:
        return False
    for key in keys:
        v = np.array([_value(f, key) for f in folds])
        m = v.mean()
        if not np.isfinite(m) or m == 0 or np.any(np.abs(v - m) > tol * abs(m)):
            return False
    return True


def _usable(folds: Sequence[Any], skip: int) -> list[Any]:
    """Folds after the first ``skip`` (by ``index`` if they have one) whose window is over."""
    out = []
    for n, f in enumerate(folds):
        d = f if isinstance(f, dict) else vars(f)
        if d.get("index", n) >= skip and d.get("complete", True):
            out.append(f)
    return out


def steady_state_reached(folds: Sequence[Any], k: int = STEADY_K, tol: float = STEADY_TOL,
                         skip: int = 1) -> bool:
    """Whether the last ``k`` complete folds (after the first ``skip``, start-up) agree.

    ``folds`` are dicts (or objects) with ``fold_length``, ``fold_width``, ``fold_height``
    in any one unit, in laying order (as :func:`detect_folds` or :meth:`FoldTracker.folds`
    give them); a fold whose ``complete`` is False is not counted.  Meant for a run loop
    that stops by itself (``[run] until = "steady"``): feed a :class:`FoldTracker` each
    frame and stop when this turns True.
    """
    usable = _usable(folds, skip)
    return len(usable) >= k and folds_agree(usable[-k:], tol)


def steady_state(folds: Sequence[dict[str, Any]], k: int = STEADY_K, tol: float = STEADY_TOL,
                 skip: int = 1, l_c: float | None = None) -> dict[str, Any]:
    """The steady-state block of ``summary.json``.

    Among the complete folds after the first ``skip``, ``steady_from_fold`` is the first
    fold j such that folds j..j+k-1 agree (:func:`folds_agree`); the values are mean and
    standard deviation (ddof=1) over folds j..last.  Not reached: ``reached`` False,
    ``steady_from_fold`` None and the values over all those folds (None if there are none).
    Never raises on short or empty lists.
    """
    folds = _usable(folds, skip)
    start = None
    for j in range(len(folds) - k + 1):
        if folds_agree(folds[j:j + k], tol):
            start = j
            break
    used = folds[start:] if start is not None else folds
    out: dict[str, Any] = {
        "reached": start is not None,
        "criterion": f"{k} successive complete folds (fold index >= {skip}) with l_f, w_f and "
                     f"h_f each within {100 * tol:g}% of their mean over those folds",
        "k": k, "tol": tol,
        "steady_from_fold": None if start is None else int(used[0].get("index", start + skip)),
        # when the first steady fold closed, and when the k-th agreeing fold's window ended
        "steady_from_time": None if start is None else used[0].get("touchdown_time"),
        "reached_at_time": None if start is None else folds[start + k - 1].get("measured_to"),
        "n_folds": len(used),
        "n_folds_considered": len(folds),
    }
    if l_c is None and used:
        l_c = used[0]["fold_length"] / used[0]["fold_length_lc"]
    for key in GEOMETRY_KEYS:
        v = np.array([f[key] for f in used], dtype=float)
        mean = float(v.mean()) if len(v) else None
        std = float(v.std(ddof=1)) if len(v) > 1 else (0.0 if len(v) == 1 else None)
        out[key] = mean
        out[key + "_std"] = std
        out[key + "_lc"] = None if mean is None else mean / l_c
        out[key + "_std_lc"] = None if std is None else std / l_c
    if used:
        c = np.array([f["contact_length"] for f in used], dtype=float)
        lines = sum(f["morphology"] == "line" for f in used)
        out["morphology"] = ("line" if lines * 2 > len(used) else "point" if lines * 2 < len(used)
                             else used[-1]["morphology"])
        out["morphology_counts"] = {"line": int(lines), "point": int(len(used) - lines)}
        out["contact_length"] = float(c.mean())
        out["contact_length_lc"] = float(c.mean()) / l_c
        sides = [f["side"] for f in used]
        out["alternating"] = bool(all(a == -b for a, b in zip(sides, sides[1:])))
    else:
        out.update(morphology=None, morphology_counts={"line": 0, "point": 0},
                   contact_length=None, contact_length_lc=None, alternating=None)
    return out
