"""Study ``geometry`` (Fig. 7, Eqs. 14-15): h_f and w_f against l_f over the steady folds of
the other studies' cases (it runs none of its own), and the critical fold length l_fc."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import dynamic, fits, paper, phase, speed_sweep
from .cases import Case
from .common import as_number, compare
from .figures import plot_geometry
from .study import Context, Study

POINT_KEYS = ("fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc",
              "morphology")


def _source_cases(ctx: Context) -> list[tuple[str, Case]]:
    """(source study, case) of the settings' ``sources``; the phase diagram's finished
    cases only (this study does not extend its bisection)."""
    s = ctx.settings
    cases: list[tuple[str, Case]] = []
    if "speed-sweep" in s["sources"]:
        cases += [("speed-sweep", c)
                  for c in speed_sweep.speed_sweep_cases(ctx.for_study("speed-sweep"))]
    if "dynamic" in s["sources"]:
        d = ctx.for_study("dynamic")
        cases.append(("dynamic", d.run_cases("case", dynamic.study_run(d.settings), [{}])[0]))
    if "phase-diagram" in s["sources"]:
        done = phase.bisection_cases(ctx.for_study("phase-diagram"))
        for c in done:
            ctx.ids.setdefault(c.row["id"], "skipped")
        cases += [("phase-diagram", c) for c in done]
    return cases


#: h_f by the part of its measurement window it is read from (the fold analysis' keys): the
#: window's mean (the default), its first frame (the closing), its largest value
HEIGHT_MEASURES = {"window": "fold_height_lc", "close": "fold_height_close_lc",
                   "max": "fold_height_max_lc"}


def _heights_by_measure(c: Case) -> dict[str, float] | None:
    """The case's steady h_f by each of HEIGHT_MEASURES: the mean over the folds its
    steady mean is over (from ``steady_from_fold`` on, or the last ``n_folds``); None if
    those folds do not give back its h_f (then which folds they were is not known)."""
    st, folds = c.steady, c.folds()
    start = st.get("steady_from_fold")
    used = ([f for f in folds if f["index"] >= start] if start is not None
            else folds[len(folds) - int(st.get("n_folds") or 0):])
    if not used or any(f.get(k) is None for f in used for k in HEIGHT_MEASURES.values()):
        return None
    out = {m: float(np.mean([f[k] for f in used])) for m, k in HEIGHT_MEASURES.items()}
    return out if abs(out["window"] - st["fold_height_lc"]) <= 1e-9 * abs(out["window"]) else None


def geometry_data(ctx: Context) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(per-case steady points, per-fold points) from the source studies' cases."""
    pts, fold_pts = [], []
    seen = set()
    for src, c in _source_cases(ctx):
        if ctx.dry or not c.ok or c.row["id"] in seen:
            continue
        seen.add(c.row["id"])
        st = c.steady
        angle = c.summary.get("stats", {}).get("max_bending_angle_deg")
        base = {"source": src, "id": c.row["id"],
                "froude": as_number(c.summary["derived"]["froude"]),
                "viscosity_ratio": as_number(c.summary["derived"]["viscosity_ratio"]),
                "spacing_lc": c.summary["derived"]["spacing_lc"], "max_bending_angle_deg": angle}
        if st.get("fold_length_lc") is not None:
            pts.append({**base, **{k: st.get(k) for k in (
                "fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc",
                "morphology", "n_folds", "reached", "fold_length_std_lc")},
                        "fold_height_by_measure_lc": _heights_by_measure(c)})
        for f in c.folds():
            fold_pts.append({**base, "index": f["index"], **{k: f.get(k) for k in POINT_KEYS}})
    return pts, fold_pts


def fit_geometry(points: list[dict[str, Any]], fold_points: list[dict[str, Any]],
                 line_contact_lc: float = 0.5) -> dict[str, Any]:
    """Eqs. 14-15 and l_fc from the steady points (one per run, like the paper's symbols);
    l_fc also from every fold."""
    lf = np.array([p["fold_length_lc"] for p in points], dtype=float)
    w = np.array([p["fold_width_lc"] for p in points], dtype=float)
    h = np.array([p["fold_height_lc"] for p in points], dtype=float)
    c = np.array([p.get("contact_length_lc") if p.get("contact_length_lc") is not None
                  else np.nan for p in points], dtype=float)
    morph = [p["morphology"] for p in points]
    point = np.array([m == "point" for m in morph])
    line = np.array([m == "line" for m in morph])
    eq15 = fits.fit_line(lf, w)
    eq14 = fits.fit_line(lf[point], h[point]) if point.any() else fits.fit_line([], [])
    plateau = float(h[line].mean()) if line.any() else None
    crit = fits.critical_fold_length(lf, c, morph, h, line_contact_lc=line_contact_lc,
                                     point_fit=eq14, plateau=plateau)
    flf = np.array([p["fold_length_lc"] for p in fold_points], dtype=float)
    fc = np.array([p["contact_length_lc"] for p in fold_points], dtype=float)
    fm = [p["morphology"] for p in fold_points]
    crit_folds = fits.critical_fold_length(flf, fc, fm, line_contact_lc=line_contact_lc)
    # the paper marks l_fc on Fig. 7(a) where h_f leaves its plateau ("below l_fc, h_f starts
    # decreasing and the morphology changes"): the primary value; the contact-length and
    # class-boundary measures are kept beside it
    primary = crit["height_intersection"] or crit_folds["contact_extrapolation"] \
        or crit["contact_extrapolation"] or crit["class_boundary"]
    return {"m": eq14["slope"], "n": eq14["intercept"], "p": eq15["slope"], "q": eq15["intercept"],
            "eq14_fit": eq14, "eq15_fit": eq15, "height_plateau_lc": plateau,
            "height_plateau_std_lc": float(h[line].std(ddof=1)) if line.sum() > 1 else None,
            "critical_fold_length_lc": primary, "critical": {"steady_points": crit,
                                                             "folds": crit_folds}}


def height_measure_sensitivity(points: list[dict[str, Any]]) -> dict[str, Any]:
    """Eq. 14 (h_f = m l_f + n over the point-contact runs) with h_f read each way of
    HEIGHT_MEASURES, on the runs that have all of them (the same runs for every measure):
    a point-contact fold's h_f keeps rising after it closes."""
    use = [p for p in points if p["morphology"] == "point" and p.get("fold_height_by_measure_lc")]
    lf = np.array([p["fold_length_lc"] for p in use], dtype=float)
    out: dict[str, Any] = {"n_runs": len(use), "n_point_runs": sum(p["morphology"] == "point"
                                                                  for p in points)}
    for m in HEIGHT_MEASURES:
        fit = fits.fit_line(lf, np.array([p["fold_height_by_measure_lc"][m] for p in use]))
        out[m] = {"m": fit["slope"], "n": fit["intercept"], "m_se": fit.get("slope_se"),
                  "n_se": fit.get("intercept_se")}
    return out


def critical_fold_length(ctx: Context) -> float | None:
    """Our l_fc from the cases the geometry study of ``ctx``'s preset reads."""
    g = ctx.for_study("geometry")
    return fit_geometry(*geometry_data(g), g.settings["line_contact_lc"])[
        "critical_fold_length_lc"]


def line_differences(g: dict[str, Any]) -> dict[str, Any]:
    """How far our Eq. 14/15 lines are from the paper's over the range they describe."""
    out: dict[str, Any] = {"eq14_max_rel": None, "eq15_max_rel": None, "eq15_range": [1, None]}
    if g.get("m") is not None:
        x = np.linspace(1.0, g.get("critical_fold_length_lc") or paper.CRITICAL_FOLD_LENGTH_LC, 50)
        out["eq14_max_rel"] = float(np.max(np.abs((g["m"] * x + g["n"]) / paper.eq14(x) - 1)))
    if g.get("p") is not None:
        hi = g["eq15_fit"].get("x_max") or 10.0
        x = np.linspace(1.0, hi, 50)
        out["eq15_max_rel"] = float(np.max(np.abs((g["p"] * x + g["q"]) / paper.eq15(x) - 1)))
        out["eq15_range"] = [1.0, hi]
    return out


def _within(v: float | None, theirs: float, what: str, tol: float = 0.2) -> dict[str, Any]:
    """A comparison row that passes within ``tol`` of the paper's value."""
    return compare(what, v, theirs, target=f"{100 * tol:g} %",
                   passed=None if v is None else abs(v / theirs - 1) < tol)


def _se(fit: dict[str, Any], k: str) -> str:
    v = fit.get(k + "_se")
    return f"{v:.3g}" if v is not None else "-"


def _comparison(g: dict[str, Any], lines: dict[str, Any]) -> list[dict[str, Any]]:
    e14, e15 = g["eq14_fit"], g["eq15_fit"]
    rows = [
        _within(g["m"], paper.M, "m (Eq. 14, point-contact h_f slope)"),
        _within(g["n"], paper.N, "n (Eq. 14 intercept)"),
        _within(g["p"], paper.P, "p (Eq. 15, w_f slope)"),
        _within(g["q"], paper.Q, "q (Eq. 15 intercept)"),
        _within(g["critical_fold_length_lc"], paper.CRITICAL_FOLD_LENGTH_LC,
                "l_fc / l_c (where the Eq. 14 line meets the line-contact h_f plateau)"),
        compare("h_f plateau above l_fc", g["height_plateau_lc"], paper.HEIGHT_PLATEAU_LC,
                "paper: ~0.9 l_c"),
    ]
    rows[0]["note"] = (f"fit over {e14['n']} point-contact runs, l_f = {e14['x_min']:.2g}-"
                       f"{e14['x_max']:.2g} l_c, SE {_se(e14, 'slope')}; the paper's own line "
                       f"through its l_fc = 4.65 and ~0.9 plateau with n = 0.05 has m = "
                       f"{(paper.HEIGHT_PLATEAU_LC - paper.N) / paper.CRITICAL_FOLD_LENGTH_LC:.3f}")
    rows[1]["note"] = (f"SE {_se(e14, 'intercept')}; the two h_f lines differ by at most "
                       f"{100 * lines['eq14_max_rel']:.1f} % over l_f = 1 l_c .. l_fc")
    rows[2]["note"] = (f"fit over {e15['n']} runs, l_f = {e15['x_min']:.2g}-{e15['x_max']:.2g}"
                       f" l_c, SE {_se(e15, 'slope')}")
    rows[3]["note"] = (f"SE {_se(e15, 'intercept')}; the two w_f lines differ by at most "
                       f"{100 * lines['eq15_max_rel']:.1f} % over l_f = 1 .. "
                       f"{lines['eq15_range'][1]:.3g} l_c")
    sens = g["height_measures"]
    for m, what in (("close", "at the fold's closing frame"), ("max", "the largest in its window")):
        for k, theirs in (("m", paper.M), ("n", paper.N)):
            rows.append(compare(f"{k} (Eq. 14) with h_f {what}", sens[m][k], theirs,
                                f"window mean on the same {sens['n_runs']} runs: "
                                f"{sens['window'][k]:.4g}" if sens["window"][k] is not None
                                else ""))
    for name, v in (("contact length of line folds extrapolated to 0 (every fold)",
                     g["critical"]["folds"]["contact_extrapolation"]),
                    ("contact length extrapolated to 0 (steady points)",
                     g["critical"]["steady_points"]["contact_extrapolation"]),
                    ("class boundary (steady points)",
                     g["critical"]["steady_points"]["class_boundary"]),
                    ("class boundary (folds)", g["critical"]["folds"]["class_boundary"])):
        rows.append(compare(f"l_fc / l_c variant: {name}", v, paper.CRITICAL_FOLD_LENGTH_LC))
    return rows


def run(ctx: Context) -> dict[str, Any]:
    pts, fold_pts = geometry_data(ctx)
    if ctx.dry:
        return {}
    g = fit_geometry(pts, fold_pts, ctx.settings["line_contact_lc"])
    g["height_measures"] = height_measure_sensitivity(pts)
    lines = line_differences(g)
    return {**{k: g[k] for k in ("m", "n", "p", "q", "critical_fold_length_lc",
                                 "height_plateau_lc", "height_plateau_std_lc")},
            "critical_fold_length_definition": "where the point-contact fit h_f = m l_f + n "
            "meets the mean h_f of the line-contact runs (Fig. 7a: h_f leaves its plateau)",
            "line_differences": lines,
            "fits": {"eq14": g["eq14_fit"], "eq15": g["eq15_fit"]}, "critical": g["critical"],
            "height_measures": {"keys": HEIGHT_MEASURES, **g["height_measures"]},
            "points": pts, "fold_points": fold_pts,
            "paper": {"m": paper.M, "n": paper.N, "p": paper.P, "q": paper.Q,
                      "critical_fold_length_lc": paper.CRITICAL_FOLD_LENGTH_LC},
            "comparison": _comparison(g, lines)}


STUDY = Study(
    "geometry", "h_f, w_f vs l_f from all runs; Eqs. 14-15 and l_fc", "Fig. 7",
    defaults={"sources": ["speed-sweep", "dynamic", "phase-diagram"], "line_contact_lc": 0.5},
    quick={"sources": ["speed-sweep"]},
    run=run, plot=plot_geometry)
