"""Study ``phase-diagram`` (Fig. 8, Eq. 16): the critical speed V_c between line and point
contact against the viscosity, by bisection in the feed speed.

The bisection is the sweep engine's :class:`sheetfold.sweep.spec.Bisect` (midpoint and
convergence), driven here rather than by the engine's planner because a case's numerics
depend on its speed (:func:`.speed_sweep.speed_case`: a0, fed length, frames) and its
predicate is the study's fold definition (:func:`.cases.refold`), neither of which a
``[bisect]`` sweep expresses.  Each round's cases of every viscosity run as one sweep
``CACHE/phase-diagram-bisect<round>/``; brackets are seeded from the speed sweep's cases.
"""

from __future__ import annotations

import math
from typing import Any

from ..sweep.spec import Bisect, assign_keys
from . import fits, paper
from .cases import Case, finished_cases
from .common import compare, tidy
from .figures import plot_phase_diagram
from .speed_sweep import fit_speed_sweep, speed_base, speed_case, speed_sweep_cases, \
    viscosity_scale
from .study import Context, Study

#: the part of this study's sweeps in the cache (``CACHE/phase-diagram-bisect<round>/``)
BISECT_PART = "bisect"


def _point(case: Case) -> bool | None:
    """The predicate: point contact (True), line contact (False), unknown (None)."""
    st = case.steady
    if not case.ok or not st.get("morphology"):
        return None
    return st["morphology"] == "point"


def _bisect(s: dict[str, Any], lo: float, hi: float) -> Bisect:
    """The bracket of one viscosity.  The study's tolerance is on the bracket ratio,
    hi / lo - 1 <= rtol; ``Bisect`` compares the width with its (geometric) midpoint,
    hi - lo <= rtol' sqrt(lo hi), the same condition for rtol' = rtol / sqrt(1 + rtol)."""
    return Bisect(key="feed.froude", dim="froude", lo=lo, hi=hi, predicate="point contact",
                  rtol=s["rtol"] / math.sqrt(1 + s["rtol"]), scale="log",
                  max_rounds=s["max_rounds"])


def _midpoint(b: Bisect, lo: float, hi: float) -> float:
    # 6 digits, not Bisect.interior's 12: the speeds (and so the case ids) of the cache
    return tidy(b.midpoint(lo, hi), 6)


def _seed(ctx: Context, mu: float, seed_cases: list[Case]) -> tuple[float, float]:
    """The bracket of one viscosity: the settings' [lo, hi], narrowed to the speed sweep's
    last line-contact and first point-contact speeds when these are ordered."""
    s = ctx.settings
    mine = [c for c in seed_cases if float(c.assign["sheet.viscosity_ratio"]) == mu]
    if mine and not ctx.dry:
        known = sorted((c.assign["feed.froude"], _point(c)) for c in mine)
        line = [f for f, p in known if p is False]
        pt = [f for f, p in known if p is True]
        if line and pt and max(line) < min(pt):
            return max(line), min(pt)
    return s["lo"], s["hi"]


def _plan_estimate(ctx: Context, groups: dict[float, dict[str, Any]], sps: dict[str, Any]
                   ) -> None:
    """A dry run: the midpoints the bisections would still need (rounds to converge from
    each bracket), recorded as estimated cases."""
    for mu, g in groups.items():
        b = g["bisect"]
        for _ in range(b.rounds_needed()):
            run = assign_keys(speed_base(sps), {"sheet.viscosity_ratio": mu,
                                                **speed_case(sps, b.midpoint(b.lo, b.hi))})
            ctx.planned.append((f"{ctx.study.name}-{BISECT_PART} (estimated)", run))


def _record(g: dict[str, Any], fr: float, c: Case) -> None:
    p = _point(c)
    g["history"].append({"froude": fr, "point": p, "id": c.row["id"],
                         "fold_length_lc": c.steady.get("fold_length_lc"),
                         "morphology": c.steady.get("morphology"), **c.numerics()})
    g.setdefault("cases", []).append(c)
    if p is None:
        g["status"] = "failed"
        g["message"] = f"case at Fr = {fr:g} has no morphology ({c.row.get('status')})"


def _advance(g: dict[str, Any], first: bool) -> None:
    """A running bracket after its round: the ends checked (first round) or narrowed to the
    midpoint's side, then converged or not."""
    h = {e["froude"]: e["point"] for e in g["history"]}
    if first:
        if h[g["lo"]] == h[g["hi"]]:
            g["status"] = "no_transition"
            g["message"] = (f"morphology {'point' if h[g['lo']] else 'line'} at both "
                            f"Fr = {g['lo']:g} and {g['hi']:g}")
            return
        if h[g["lo"]]:
            g["status"] = "inverted"
            g["message"] = "point contact at the low end, line at the high end"
            return
    else:
        mid = g["history"][-1]["froude"]
        if h[mid]:
            g["hi"] = mid
        else:
            g["lo"] = mid
    if g["bisect"].converged(g["lo"], g["hi"]):
        g["status"] = "converged"


def phase_brackets(ctx: Context) -> dict[float, dict[str, Any]]:
    """Run the bisections; per viscosity: the bracket history and the cases."""
    s = ctx.settings
    sp_ctx = ctx.for_study("speed-sweep")
    sps = sp_ctx.settings
    seed_cases = speed_sweep_cases(sp_ctx) if s["seed_from_speed_sweep"] else []
    groups: dict[float, dict[str, Any]] = {}
    for mu in map(float, s["viscosity_ratios"]):
        lo, hi = _seed(ctx, mu, seed_cases)
        groups[mu] = {"viscosity_ratio": mu, "lo": lo, "hi": hi, "history": [],
                      "status": "running", "seeded": (lo, hi) != (s["lo"], s["hi"]),
                      "bisect": _bisect(s, lo, hi)}
    # round 0: the bracket ends (speed-sweep cases when seeded: cached); then the midpoints
    for rnd in range(s["max_rounds"] + 1):
        running = {mu: g for mu, g in groups.items() if g["status"] == "running"}
        todo = [(mu, x) for mu, g in running.items()
                for x in ([g["lo"], g["hi"]] if rnd == 0
                          else [_midpoint(g["bisect"], g["lo"], g["hi"])])]
        if not todo:
            break
        assigns = [{"sheet.viscosity_ratio": mu, **speed_case(sps, fr)} for mu, fr in todo]
        cs = ctx.run_cases(f"{BISECT_PART}{rnd}", speed_base(sps), assigns)
        if ctx.dry:
            _plan_estimate(ctx, groups, sps)
            return groups
        for (mu, fr), c in zip(todo, cs):
            _record(groups[mu], fr, c)
        for g in running.values():
            if g["status"] == "running":
                _advance(g, rnd == 0)
    for g in groups.values():
        if g["status"] == "running":
            g["status"] = "max_rounds"
    return groups


def bisection_cases(ctx: Context) -> list[Case]:
    """The finished cases of this study's bisections (for the geometry study), without
    running more.  ``ctx``: this study's context."""
    steady_folds = ctx.for_study("speed-sweep").settings.get("steady_folds", 3)
    return finished_cases(ctx, f"{ctx.study.name}-{BISECT_PART}*", steady_folds)


def _row(mu: float, g: dict[str, Any], sweep: dict[str, Any], mu_star: float,
         lfc_ours: float | None) -> dict[str, Any]:
    """One viscosity: V_c from the bisection, from Eq. 16 (the paper's and our l_fc) and
    where the speed sweep's l_f curve crosses the paper's l_fc."""
    table = [(r["viscosity_ratio"], r["phi"]) for r in sweep["phi"] if r["phi"] is not None]
    ok = g["status"] in ("converged", "max_rounds")
    vc = math.sqrt(g["lo"] * g["hi"]) if ok else None
    phi, inside = fits.interp_phi(mu, table) if table else (None, False)
    curve = next((cv for cv in sweep["curves"] if cv["viscosity_ratio"] == mu), None)
    vc_curve = None
    if curve:
        pts = [p for p in curve["points"] if p["fold_length_lc"]]
        if len(pts) >= 2:
            vc_curve = fits.crossing([p["froude"] for p in pts],
                                     [p["fold_length_lc"] for p in pts],
                                     paper.CRITICAL_FOLD_LENGTH_LC)
    return {"viscosity_ratio": mu, "viscosity": mu * mu_star,
            "critical_froude_sim": vc, "bracket": [g["lo"], g["hi"]],
            "status": g["status"], "message": g.get("message", ""),
            "seeded_from_speed_sweep": g["seeded"],
            "phi": phi, "phi_interpolated_inside_fit": inside,
            "critical_froude_eq16": paper.eq16(phi) if phi else None,
            "critical_froude_eq16_our_lfc": paper.eq16(phi, lfc_ours)
            if phi and lfc_ours else None,
            "critical_froude_from_speed_curve": vc_curve,
            "history": g["history"]}


def run(ctx: Context) -> dict[str, Any]:
    # the geometry study reads this study's cases: imported here to keep the imports acyclic
    from .geometry import critical_fold_length

    groups = phase_brackets(ctx)
    if ctx.dry:
        return {}
    sp_ctx = ctx.for_study("speed-sweep")
    sweep = fit_speed_sweep(speed_sweep_cases(sp_ctx), sp_ctx.settings)
    lfc_ours = critical_fold_length(ctx)
    mu_star = viscosity_scale(sp_ctx.settings)
    rows = [_row(mu, g, sweep, mu_star, lfc_ours) for mu, g in groups.items()]
    comparison = [compare(f"V_c/sqrt(gH), mu/mu_* = {r['viscosity_ratio']:g}: sim vs Eq. 16",
                          r["critical_froude_sim"], r["critical_froude_eq16"],
                          "Eq. 16 with our phi(mu) (the paper's phi is not given); "
                          f"bisection {r['status']}") for r in rows]
    return {"rows": rows, "critical_fold_length_lc_ours": lfc_ours,
            "predicate": "steady morphology == 'point' (fold analysis: contact length < "
                         "0.5 l_c)", "comparison": comparison,
            "note": "Fig. 8's simulated points are not given numerically; Eq. 16 is overlaid "
                    "with our phi(mu)"}


STUDY = Study(
    "phase-diagram", "Critical speed V_c vs viscosity; Eq. 16", "Fig. 8",
    defaults={"viscosity_ratios": [0.0, 0.925, 1.85, 3.7, 5.55, 7.4], "lo": 0.28, "hi": 4.5,
              "rtol": 0.05, "max_rounds": 8, "seed_from_speed_sweep": True,
              "fold_definition": "alternating"},
    quick={"viscosity_ratios": [0.0, 2.0], "lo": 0.7, "hi": 2.0, "rtol": 0.2, "max_rounds": 2},
    run=run, plot=plot_phase_diagram)
