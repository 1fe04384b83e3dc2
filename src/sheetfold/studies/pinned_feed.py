"""Study ``pinned-feed`` (Figs. 6-8 with the paper's feed, a subset): the steady folds of the
speed sweep's sheet fed through a pin (``numerics.feed_boundary = "pinned"``: the feed
point moves at V0 and the first segment turns freely, the paper's Eq. 9 read literally)
beside the clamped default (the sheet leaves the feed along the feed direction).

It runs the pinned cases at a subset of the speed sweep's viscosities and speeds, with
the speed sweep's numerics for each speed (:func:`.speed_sweep.grid_assigns`), and reads
the clamped ones from the speed sweep's own cases; per feed it fits Eq. 13 (phi per
viscosity), Eqs. 14-15 over its steady points, and V_c the paper's way (where l_f(V0)
crosses l_fc = 4.65 l_c) against Eq. 16 with that feed's phi.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import fits, paper
from .cases import Case
from .common import compare
from .figures import plot_pinned_feed
from .geometry import fit_geometry
from .speed_sweep import fit_speed_sweep, grid_assigns, speed_base, speed_sweep_cases
from .study import Context, Study

FEEDS = ("clamped", "pinned")
#: what each feed's steady point keeps (for Eqs. 14-15 and the rows)
POINT_KEYS = ("fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc",
              "morphology", "n_folds", "reached")


def _cases(ctx: Context) -> dict[str, dict[tuple[float, float], Case]]:
    """The cases of each feed by (viscosity ratio, Froude number)."""
    sweep = ctx.for_study("speed-sweep")
    ss, s = sweep.settings, ctx.settings
    pairs = [(float(mu), float(fr)) for mu in s["viscosity_ratios"] for fr in s["froudes"]]
    missing = [p for p in pairs if p[0] not in ss["viscosity_ratios"] or p[1] not in ss["froudes"]]
    if missing:
        raise ValueError(f"pinned-feed: {missing} not in the speed sweep's grid (its "
                         "viscosity_ratios and froudes): the clamped cases are its own")
    pinned = ctx.run_cases("grid", speed_base(ss),
                           grid_assigns(ss, pairs, {"numerics.feed_boundary": "pinned"}))
    clamped = {(float(c.assign["sheet.viscosity_ratio"]), float(c.assign["feed.froude"])): c
               for c in speed_sweep_cases(sweep)}
    return {"clamped": {p: clamped[p] for p in pairs}, "pinned": dict(zip(pairs, pinned))}


def _point(c: Case) -> dict[str, Any]:
    st = c.steady if c.ok else {}
    return {k: st.get(k) for k in POINT_KEYS}


def _critical_froude(curve: dict[str, Any]) -> float | None:
    """The paper's V_c: where the steady l_f(V0) crosses l_fc (log-log interpolation)."""
    pts = [p for p in curve["points"] if p["fold_length_lc"] is not None]
    if len(pts) < 2:
        return None
    return fits.crossing([p["froude"] for p in pts], [p["fold_length_lc"] for p in pts],
                         paper.CRITICAL_FOLD_LENGTH_LC)


def _feed_summary(cases: dict[tuple[float, float], Case], ss: dict[str, Any]) -> dict[str, Any]:
    """One feed's Eq. 13 (phi per viscosity), Eqs. 14-15 and V_c per viscosity."""
    sweep = fit_speed_sweep(list(cases.values()), ss)
    pts = [p for p in (_point(c) for c in cases.values()) if p["fold_length_lc"] is not None]
    geom = fit_geometry(pts, pts) if pts else {}
    critical = []
    for r, curve in zip(sweep["phi"], sweep["curves"]):
        v = _critical_froude(curve)
        eq16 = paper.eq16(r["phi"]) if r.get("phi") else None
        critical.append({"viscosity_ratio": r["viscosity_ratio"], "critical_froude_crossing": v,
                         "critical_froude_eq16": eq16,
                         "relative": v / eq16 - 1 if v is not None and eq16 else None})
    return {"phi": sweep["phi"], "curves": sweep["curves"], "critical": critical,
            **{k: geom.get(k) for k in ("m", "n", "p", "q", "height_plateau_lc",
                                        "critical_fold_length_lc")}}


def _rows(by_feed: dict[str, dict[tuple[float, float], Case]]) -> list[dict[str, Any]]:
    rows = []
    for (mu, fr), pinned in by_feed["pinned"].items():
        a, b = _point(by_feed["clamped"][(mu, fr)]), _point(pinned)
        diff = {}
        for k in ("fold_length_lc", "fold_width_lc", "fold_height_lc"):
            diff[k] = (b[k] / a[k] - 1) if a[k] and b[k] is not None else None
        rows.append({"viscosity_ratio": mu, "froude": fr, "clamped": a, "pinned": b,
                     "pinned_over_clamped_minus_1": diff})
    return rows


def _comparison(feeds: dict[str, Any], rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    d = [r["pinned_over_clamped_minus_1"]["fold_length_lc"] for r in rows]
    d = [v for v in d if v is not None]
    if d:
        out.append(compare("pinned feed: l_f / clamped l_f - 1, median over the subset",
                           float(np.median(d)), None, f"range {min(d):+.3f} to {max(d):+.3f} "
                           f"over {len(d)} of {len(rows)} (mu, V0) points"))
    for feed in FEEDS:
        f = feeds[feed]
        for r in f["phi"]:
            out.append(compare(f"{feed} feed: phi(mu), mu/mu_* = {r['viscosity_ratio']:g}",
                               r.get("phi"), None, "paper gives no phi values"))
        for r in f["critical"]:
            out.append(compare(f"{feed} feed: V_c / sqrt(gH) where l_f crosses 4.65 l_c, "
                               f"mu/mu_* = {r['viscosity_ratio']:g}",
                               r["critical_froude_crossing"], r["critical_froude_eq16"],
                               "paper: Eq. 16 with this feed's phi"))
        for k, theirs in (("m", paper.M), ("n", paper.N), ("p", paper.P), ("q", paper.Q)):
            out.append(compare(f"{feed} feed: {k} (Eqs. 14-15 over the subset)", f.get(k), theirs))
    return out


def run(ctx: Context) -> dict[str, Any]:
    by_feed = _cases(ctx)
    if ctx.dry:
        return {}
    ss = ctx.for_study("speed-sweep").settings
    feeds = {feed: _feed_summary(by_feed[feed], ss) for feed in FEEDS}
    rows = _rows(by_feed)
    return {"feeds": feeds, "rows": rows,
            "cases": [c.compact() for c in by_feed["pinned"].values()],
            "comparison": _comparison(feeds, rows)}


STUDY = Study(
    "pinned-feed", "Figs. 6-8 with the paper's pinned feed beside the clamped default",
    "Figs. 6-8",
    defaults={"viscosity_ratios": [0.0, 7.4], "froudes": [0.2, 0.4, 0.8, 1.6, 3.2]},
    quick={"viscosity_ratios": [0.0, 2.0], "froudes": [0.7, 1.4]},
    run=run, plot=plot_pinned_feed)
