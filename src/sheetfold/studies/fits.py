"""The fits of the paper's laws, on plain arrays (tested on synthetic data with known answers).

* :func:`fit_line` — least squares ``y = a x + b`` with standard errors (Eqs. 14, 15, Fig. 3).
* :func:`fit_proportional` — ``y = a x`` through the origin (Fig. 3: w_f = 3.35 l_c).
* :func:`fit_inertial` — Eq. 13, ``l_f/l_c = phi / Fr`` over the inertial points of one
  viscosity; which points are inertial is decided by ``V0^2/(g l_f) >= ratio``.
* :func:`loglog_slope` — the slope of ``log l_f`` against ``log Fr`` over the fastest points.
* :func:`critical_fold_length` — l_fc, where line contact turns into point contact, three
  ways: the line-contact length extrapolated to zero, the boundary between the two classes,
  and where the point-contact h_f line (Eq. 14) meets the line-contact plateau.
* :func:`crossing` — where a sampled curve crosses a level (log-log interpolation): V_c from
  l_f(V0) at l_f = l_fc, the way the paper read Fig. 8 off Fig. 6.
* :func:`interp_phi` — phi(mu) between the fitted viscosities (piecewise linear in mu/mu_*).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np


def _arrays(*xs: Sequence[float]) -> list[np.ndarray]:
    out = [np.asarray(x, dtype=float) for x in xs]
    ok = np.ones(len(out[0]), dtype=bool)
    for a in out:
        if a.shape != out[0].shape:
            raise ValueError("arrays of different lengths")
        ok &= np.isfinite(a)
    return [a[ok] for a in out]


def fit_line(x: Sequence[float], y: Sequence[float]) -> dict[str, Any]:
    """``y = slope x + intercept`` by least squares; NaN entries are dropped.

    Returns ``slope``, ``intercept``, their standard errors, ``r2``, ``n``, ``rms`` and the
    x range.  Fewer than 2 points: slope and intercept are None.
    """
    x, y = _arrays(x, y)
    n = len(x)
    out: dict[str, Any] = {"n": int(n), "slope": None, "intercept": None, "slope_se": None,
                           "intercept_se": None, "r2": None, "rms": None,
                           "x_min": float(x.min()) if n else None,
                           "x_max": float(x.max()) if n else None}
    if n < 2 or np.ptp(x) == 0:
        return out
    A = np.column_stack([x, np.ones(n)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    ss_res = float(res @ res)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    out.update(slope=float(coef[0]), intercept=float(coef[1]),
               r2=1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0,
               rms=math.sqrt(ss_res / n))
    if n > 2:
        cov = ss_res / (n - 2) * np.linalg.inv(A.T @ A)
        out.update(slope_se=float(math.sqrt(cov[0, 0])), intercept_se=float(math.sqrt(cov[1, 1])))
    return out


def fit_proportional(x: Sequence[float], y: Sequence[float]) -> dict[str, Any]:
    """``y = slope x`` through the origin; ``slope_se`` and ``rms``."""
    x, y = _arrays(x, y)
    n = len(x)
    if n == 0 or not (x @ x) > 0:
        return {"n": int(n), "slope": None, "slope_se": None, "rms": None}
    a = float(x @ y / (x @ x))
    res = y - a * x
    se = math.sqrt(float(res @ res) / (n - 1) / float(x @ x)) if n > 1 else None
    return {"n": int(n), "slope": a, "slope_se": se, "rms": math.sqrt(float(res @ res) / n)}


def inertia_ratio(froude: np.ndarray | float, fold_length_lc: np.ndarray | float,
                  height_lc: float) -> np.ndarray | float:
    """``V0^2 / (g l_f)`` = Fr^2 H / l_f: kinetic over gravitational energy of a fold (Eq. 11)."""
    return np.asarray(froude) ** 2 * height_lc / np.asarray(fold_length_lc)


def fit_inertial(froude: Sequence[float], fold_length_lc: Sequence[float], *,
                 height_lc: float = 9.0, ratio: float = 10.0, min_points: int = 2
                 ) -> dict[str, Any]:
    """Eq. 13, ``l_f/l_c = phi / Fr``, over the inertial points of one viscosity.

    A point is inertial if ``V0^2/(g l_f) >= ratio`` (the paper: "much larger than 1").
    phi is the geometric mean of ``Fr l_f/l_c`` over those points (least squares in log
    space, every point weighted by its relative error).  If fewer than ``min_points`` points
    are inertial, the fastest ``min_points`` are used and ``regime_ok`` is False.

    Returns ``phi``, ``phi_se`` (standard error of the mean of log phi, times phi),
    ``scatter`` (relative rms of ``Fr l_f / phi`` about 1), ``froude_used``, ``n``,
    ``froude_min`` / ``froude_max`` (the validity range of the fit), ``regime_ok``.
    """
    fr, lf = _arrays(froude, fold_length_lc)
    order = np.argsort(fr)
    fr, lf = fr[order], lf[order]
    out: dict[str, Any] = {"phi": None, "phi_se": None, "scatter": None, "n": 0,
                           "froude_used": [], "froude_min": None, "froude_max": None,
                           "ratio": ratio, "regime_ok": False}
    if len(fr) == 0:
        return out
    inertial = inertia_ratio(fr, lf, height_lc) >= ratio
    use = inertial.copy()
    regime_ok = bool(use.sum() >= min_points)
    if not regime_ok:
        use = np.zeros(len(fr), dtype=bool)
        use[-min(min_points, len(fr)):] = True
    logs = np.log(fr[use] * lf[use])
    phi = float(np.exp(logs.mean()))
    n = int(use.sum())
    se = float(phi * logs.std(ddof=1) / math.sqrt(n)) if n > 1 else None
    rel = fr[use] * lf[use] / phi - 1.0
    out.update(phi=phi, phi_se=se, scatter=float(np.sqrt((rel ** 2).mean())), n=n,
               froude_used=[float(v) for v in fr[use]], froude_min=float(fr[use].min()),
               froude_max=float(fr[use].max()), regime_ok=regime_ok)
    return out


def loglog_slope(froude: Sequence[float], fold_length_lc: Sequence[float], n_high: int = 3
                 ) -> dict[str, Any]:
    """Slope of ``log l_f`` vs ``log Fr`` over the ``n_high`` fastest points (target -1)."""
    fr, lf = _arrays(froude, fold_length_lc)
    order = np.argsort(fr)
    fr, lf = fr[order][-n_high:], lf[order][-n_high:]
    fit = fit_line(np.log(fr), np.log(lf))
    return {"slope": fit["slope"], "slope_se": fit["slope_se"], "n": fit["n"],
            "froude_used": [float(v) for v in fr]}


def critical_fold_length(fold_length_lc: Sequence[float], contact_length_lc: Sequence[float],
                         morphology: Sequence[str], fold_height_lc: Sequence[float] | None = None,
                         *, line_contact_lc: float = 0.5, point_fit: dict | None = None,
                         plateau: float | None = None) -> dict[str, Any]:
    """l_fc, the fold length below which folds are in point contact, measured three ways.

    * ``contact_extrapolation`` (the primary value): over the line-contact folds, the
      contact length is linear in l_f and vanishes at l_fc: ``contact = a (l_f - l_fc)``.
    * ``class_boundary``: midway between the longest point-contact fold and the shortest
      line-contact fold when the classes separate (else where the misclassified count is
      smallest); ``classes_overlap`` says whether they do.
    * ``height_intersection``: where the point-contact fit ``h_f = m l_f + n`` (``point_fit``,
      slope/intercept) meets the line-contact plateau ``plateau`` (mean h_f of line folds).
    """
    lf = np.asarray(fold_length_lc, dtype=float)
    c = np.asarray(contact_length_lc, dtype=float)
    morph = np.asarray(list(morphology), dtype=object)
    ok = np.isfinite(lf) & np.isfinite(c)
    lf, c, morph = lf[ok], c[ok], morph[ok]
    line = morph == "line"
    point = morph == "point"
    out: dict[str, Any] = {"contact_extrapolation": None, "contact_fit": None,
                           "class_boundary": None, "classes_overlap": None,
                           "height_intersection": None, "n_line": int(line.sum()),
                           "n_point": int(point.sum())}
    if line.sum() >= 2:
        fit = fit_line(lf[line], c[line])
        out["contact_fit"] = fit
        if fit["slope"] and fit["slope"] > 0:
            out["contact_extrapolation"] = -fit["intercept"] / fit["slope"]
    if line.any() and point.any():
        lo, hi = float(lf[point].max()), float(lf[line].min())
        out["classes_overlap"] = bool(lo >= hi)
        if lo < hi:
            out["class_boundary"] = 0.5 * (lo + hi)
            out["class_gap"] = [lo, hi]
        else:
            cand = np.sort(lf)
            mids = 0.5 * (cand[1:] + cand[:-1])
            errs = [int((point & (lf > m)).sum() + (line & (lf < m)).sum()) for m in mids]
            best = int(np.argmin(errs))
            out["class_boundary"] = float(mids[best])
            out["misclassified"] = errs[best]
    if point_fit and point_fit.get("slope") and plateau is not None:
        out["height_intersection"] = (plateau - point_fit["intercept"]) / point_fit["slope"]
    return out


def crossing(x: Sequence[float], y: Sequence[float], level: float, log: bool = True
             ) -> float | None:
    """The first x where the sampled curve y(x) (sorted by x) crosses ``level``.

    Interpolated linearly in (log x, log y) with ``log`` (l_f ~ V0^-1 is a line there).
    None if it never crosses.
    """
    x, y = _arrays(x, y)
    order = np.argsort(x)
    x, y = x[order], y[order]
    if log:
        if (x <= 0).any() or (y <= 0).any() or level <= 0:
            raise ValueError("log interpolation needs positive values")
        x, y, level = np.log(x), np.log(y), math.log(level)
    d = y - level
    for i in range(len(x) - 1):
        if d[i] == 0:
            return float(np.exp(x[i]) if log else x[i])
        if d[i] * d[i + 1] < 0:
            t = d[i] / (d[i] - d[i + 1])
            v = x[i] + t * (x[i + 1] - x[i])
            return float(np.exp(v) if log else v)
    if len(d) and d[-1] == 0:
        return float(np.exp(x[-1]) if log else x[-1])
    return None


def interp_phi(viscosity_ratio: float, table: Sequence[tuple[float, float]]) -> tuple[float, bool]:
    """phi at ``viscosity_ratio`` from ``(mu/mu_*, phi)`` pairs: piecewise linear between
    them, held constant outside; returns (phi, inside the fitted range)."""
    pts = sorted((float(m), float(p)) for m, p in table if p is not None)
    if not pts:
        raise ValueError("no phi values to interpolate")
    ms = np.array([m for m, _ in pts])
    ps = np.array([p for _, p in pts])
    inside = bool(ms[0] - 1e-12 <= viscosity_ratio <= ms[-1] + 1e-12)
    return float(np.interp(viscosity_ratio, ms, ps)), inside
