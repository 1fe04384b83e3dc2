"""Study ``speed-sweep`` (Fig. 6, Eq. 13): the steady fold length against the feed speed for
several viscosities; the inertial law l_f = phi(mu) / Fr and its log-log slope.  Its cases
also seed the phase diagram's bisection and feed the geometry study."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import config
from . import fits, paper
from .cases import Case
from .common import compare, dt_for, sim_base, tidy
from .figures import plot_speed_sweep
from .study import Context, Study


def lf_guess(froude: float, s: dict[str, Any]) -> float:
    """An a-priori fold length (l_c) for a case's resolution and run length only."""
    return min(s["guess_gravitational_lc"], s["guess_phi"] / froude)


def speed_case(s: dict[str, Any], froude: float) -> dict[str, Any]:
    """The per-speed numerics: a0 resolves the expected fold with ``particles_per_fold``
    particles (at most ``max_spacing_lc``), the run is capped at ``folds`` expected folds."""
    g = lf_guess(froude, s)
    a0 = tidy(min(s["max_spacing_lc"], g / s["particles_per_fold"]), 3)
    fed = tidy(max(s["min_fed_length_lc"], s["folds"] * g + s["startup_lc"]), 3)
    frames = int(math.ceil(s["frames_per_fold"] * fed / g))
    return {"feed.froude": float(froude), "numerics.spacing_lc": a0,
            "run.fed_length_lc": fed, "run.frames": frames}


def speed_base(s: dict[str, Any]) -> dict[str, Any]:
    """The base run dict the per-speed assignments (:func:`speed_case`) are applied to."""
    return sim_base({**s, "froude": 1.0, "fed_length_lc": 10.0, "frames": 10})


def viscosity_scale(s: dict[str, Any]) -> float:
    """mu_* = rho sqrt(g H^3) of the study's sheet (``Derived.viscosity_scale``)."""
    return config.from_dict(speed_base(s)).derived.viscosity_scale


def grid_assigns(s: dict[str, Any], pairs: list[tuple[float, float]],
                 extra: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """The assignments of the (viscosity ratio, Froude number) pairs over
    :func:`speed_base`, with the per-speed numerics and ``extra`` keys (a dt of its own per
    case when ``dt_factor`` != 1)."""
    from ..sweep.spec import assign_keys

    assigns = [{"sheet.viscosity_ratio": float(mu), **speed_case(s, fr), **(extra or {})}
               for mu, fr in pairs]
    if s["dt_factor"] != 1:
        base = speed_base(s)
        for a in assigns:
            a["numerics.dt"] = dt_for(assign_keys(base, a), s["dt_factor"])
    return assigns


def speed_sweep_cases(ctx: Context) -> list[Case]:
    """The grid's cases (viscosity x speed), run or from the cache."""
    s = ctx.settings
    pairs = [(mu, fr) for mu in s["viscosity_ratios"] for fr in s["froudes"]]
    return ctx.run_cases("grid", speed_base(s), grid_assigns(s, pairs))


def _point(c: Case) -> dict[str, Any]:
    """One point of a Fig. 6 curve."""
    st = c.steady
    return {"froude": c.assign["feed.froude"], "fold_length_lc": st.get("fold_length_lc"),
            "fold_length_std_lc": st.get("fold_length_std_lc"),
            "fold_width_lc": st.get("fold_width_lc"),
            "fold_height_lc": st.get("fold_height_lc"),
            "morphology": st.get("morphology"), "n_folds": st.get("n_folds"),
            "reached": st.get("reached"), "status": c.row.get("status"),
            **{k: v for k, v in c.numerics().items() if k in ("spacing_lc", "dt")},
            "max_bending_angle_deg": c.summary.get("stats", {}).get("max_bending_angle_deg")}


def fit_speed_sweep(cases: list[Case], s: dict[str, Any]) -> dict[str, Any]:
    """phi(mu) (Eq. 13) and the high-speed slope per viscosity, from the steady l_f."""
    by: dict[float, list[Case]] = {}
    for c in cases:
        by.setdefault(float(c.assign["sheet.viscosity_ratio"]), []).append(c)
    mu_star = viscosity_scale(s)
    phi_rows, curves = [], []
    for mu, cs in sorted(by.items()):
        pts = [_point(c) for c in cs]
        good = [p for p in pts if p["fold_length_lc"] is not None]
        fr = [p["froude"] for p in good]
        lf = [p["fold_length_lc"] for p in good]
        inert = fits.fit_inertial(fr, lf, height_lc=s["height_lc"], ratio=s["inertial_ratio"],
                                  min_points=s["min_inertial_points"])
        slope = fits.loglog_slope(fr, lf, s["slope_points"])
        phi_rows.append({"viscosity_ratio": mu, "viscosity": mu * mu_star, **inert,
                         "slope": slope["slope"], "slope_se": slope["slope_se"],
                         "slope_froude": slope["froude_used"]})
        curves.append({"viscosity_ratio": mu, "viscosity": mu * mu_star, "points": pts})
    return {"phi": phi_rows, "curves": curves}


def _comparison(phi_rows: list[dict[str, Any]], s: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for r in phi_rows:
        sl = r["slope"]
        rows.append(compare(f"log-log slope at high speed, mu/mu_* = {r['viscosity_ratio']:g}",
                            sl, paper.INERTIAL_SLOPE,
                            f"Fr = {', '.join(f'{v:g}' for v in r['slope_froude'])}",
                            target="10 %", passed=None if sl is None else
                            abs(sl / paper.INERTIAL_SLOPE - 1) < 0.1))
        rows.append(compare(f"phi(mu), mu/mu_* = {r['viscosity_ratio']:g}", r["phi"], None,
                            f"fit over Fr = {', '.join(f'{v:g}' for v in r['froude_used'])} "
                            f"(inertial: V0^2/(g l_f) >= {s['inertial_ratio']:g}: "
                            f"{r['regime_ok']}); paper gives no phi values"))
    return rows


def run(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    cases = speed_sweep_cases(ctx)
    if ctx.dry:
        return {}
    fit = fit_speed_sweep(cases, s)
    slopes = [r["slope"] for r in fit["phi"] if r["slope"] is not None]
    return {"phi": fit["phi"], "curves": fit["curves"],
            "slope": float(np.mean(slopes)) if slopes else None,
            "slope_target": paper.INERTIAL_SLOPE,
            "mu_star": viscosity_scale(s),
            "cases": [c.compact() for c in cases], "comparison": _comparison(fit["phi"], s),
            "note": "Fig. 6's points are not given numerically: only the law (Eq. 13, slope -1) "
                    "is overlaid, with our phi"}


STUDY = Study(
    "speed-sweep", "l_f vs V0 for four viscosities; Eq. 13 and phi(mu)", "Fig. 6",
    defaults={
        # mu = 0, 250, 500, 1000, 2000 Pa s for the paper-like sheet (mu_* = 270 Pa s): Table I
        "viscosity_ratios": [0.0, 0.925, 1.85, 3.7, 7.4],
        "froudes": [0.1, 0.14, 0.2, 0.28, 0.4, 0.56, 0.8, 1.1, 1.6, 2.2, 3.2, 4.5],
        "height_lc": paper.HEIGHT_LC, "method": "auto", "contact_stiffness_factor": 1000.0,
        "dt_factor": 1.0, "max_spacing_lc": 0.1, "particles_per_fold": 40,
        "guess_phi": 4.5, "guess_gravitational_lc": 8.5, "folds": 12, "startup_lc": 10.0,
        "min_fed_length_lc": 30.0, "frames_per_fold": 30, "until": "steady", "steady_folds": 4,
        "inertial_ratio": 10.0, "min_inertial_points": 2, "slope_points": 3,
        "fold_definition": "alternating"},
    quick={"viscosity_ratios": [0.0, 2.0], "froudes": [0.7, 1.0, 1.4, 2.0],
           "contact_stiffness_factor": 10.0, "max_spacing_lc": 0.13, "particles_per_fold": 16,
           "folds": 8, "startup_lc": 6.0, "min_fed_length_lc": 16.0, "frames_per_fold": 12,
           "steady_folds": 3, "inertial_ratio": 2.0},
    run=run, plot=plot_speed_sweep)
