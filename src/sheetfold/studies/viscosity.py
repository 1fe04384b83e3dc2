"""Study ``viscosity``: does viscosity shorten the fold (issue #14, item 1)?

The paper says l_f falls as the viscosity rises (Figs. 6, 8); our defaults show no trend
(speed-sweep).  This study runs the same sheet in several *families* of cases and asks, in
each, whether l_f at the highest viscosity differs from l_f at mu = 0 by more than
``trend_se`` standard errors of the difference:

* ``literal``: every paper-literal option at once (pinned feed, contact_damping_ratio = 0,
  paper insertion and start, kinetic friction, ``bending_form = "paper"``) with the
  reference integrator, at ``viscosity_ratios`` x ``froudes``, each over ``realisations``
  (initial tilts: the literal runs are irregular, so each tilt is another realisation), at
  a0 and a0/2, and at dt/2 where dt matters (the undamped contact spring);
* ``options``: our defaults with the reference integrator, and each literal option alone
  on them (lambda = 0.001 per step among them), at two viscosities, to name the options
  that make a viscosity trend;
* ``ours``: our defaults (the studies' integrator) beside them, at the same points, at a0
  and a0/2, and towards the viscosity where it matters physically (viscous number
  Vi = mu V0 / (E l_f) ~ 0.1-1: mu ~ 1e7 Pa s), as far as the explicit bending kicks'
  viscous step limit lets us (``high_cases``, ``limit_cases``, each over
  ``high_realisations``).

Means are over every complete fold from ``skip_folds`` on, pooled over the realisations (the
literal runs rarely meet the steady criterion; the same folds are used whether or not they
do); the standard error treats the folds as independent.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from ..params import OPTION_CHOICES
from . import paper
from .cases import Case
from .common import dt_for, resolve_method, sim_base, tidy
from .convergence import pooled_fold_stats
from .figures import plot_viscosity
from .study import Context, Study

#: each paper-literal option alone: its assignment (docs/model.md, params.OPTION_CHOICES)
LITERAL_OPTIONS: dict[str, dict[str, Any]] = {
    **{name: {f"numerics.{name}": paper_value}
       for name, (_, paper_value, _) in OPTION_CHOICES.items()},
    "contact_damping_ratio": {"numerics.contact_damping_ratio": 0.0},
    "numerical_damping": {"numerics.numerical_damping": paper.QUASISTATIC_LAMBDA},
}
#: the options of the "paper-literal" set (lambda per step left out: at the reference's dt of
#: 60 ns it is a drag of 1.7e4 /s that stops the sheet falling; it is run alone)
LITERAL_SET = ("bending_form", "friction_model", "feed_boundary", "insertion", "start",
               "contact_damping_ratio")
#: the label suffix of the rows measured with the touchdown-bounded folds
TOUCHDOWN = "; touchdown folds"
#: a part's suffix -> the numerics variant of its rows (the rest: a0 and the automatic dt)
VARIANTS = {"a0half": "a0/2", "dthalf": "dt/2"}
#: what the JSON keeps of each case (its fold values are in the rows; a JSON under 200 KB)
CASE_KEYS = ("id", "status", "set", "method", "spacing_lc", "dt", "dt_limiting_term",
             "contact_stiffness_factor", "froude", "viscosity_ratio", "fed_length_lc",
             "steps", "wall_seconds", "max_bending_angle_deg", "stop", "n_folds", "error")
ROW_KEYS = ("options", "viscosity_ratio", "froude", "spacing_lc", "dt", "n_realisations",
            "fold_length_lc", "fold_length_se_lc", "fold_width_lc", "fold_height_lc",
            "morphology", "steady")


def literal_assign() -> dict[str, Any]:
    """Every paper-literal option of :data:`LITERAL_SET` as one assignment."""
    return {k: v for name in LITERAL_SET for k, v in LITERAL_OPTIONS[name].items()}


def _base(s: dict[str, Any]) -> dict[str, Any]:
    return sim_base({**s, "froude": 1.0, "fed_length_lc": 10.0, "frames": 10})


def _fed(s: dict[str, Any], froude: float, family: str, fed: float | None
         ) -> tuple[float, dict[str, Any]]:
    """The fed length and run keys of a case: the literal families a fixed length (their
    folds are short and irregular), ours until steady, capped at ``ours_folds`` expected
    folds (the speed sweep's guess of l_f) after the start-up."""
    if family == "ours":
        guess = min(s["guess_gravitational_lc"], s["guess_phi"] / froude)
        cap = tidy(s["ours_folds"] * guess + s["startup_lc"], 3)
        return cap, {"run.until": "steady", "run.steady_folds": s["steady_folds"]}
    return float(s["fed_length_lc"] if fed is None else fed), {}


def _assigns(s: dict[str, Any], family: str, extra: dict[str, Any],
             points: list[tuple[float, float]], a0_factor: float = 1.0, dt_factor: float = 1.0,
             tilts: list[float] | None = None, fed: float | None = None
             ) -> list[dict[str, Any]]:
    """One assignment per (speed, viscosity) point x realisation of a family."""
    # at call time: the sweep package loads its I/O stack (netCDF), which `sheetfold run`
    # must not load (the registry imports every study)
    from ..sweep.spec import assign_keys

    base = _base(s)
    out = []
    for fr, mu in points:
        fed_fr, keys = _fed(s, fr, family, fed)
        for tilt in (s["realisations"] if tilts is None else tilts):
            a = {"sheet.viscosity_ratio": float(mu), "feed.froude": float(fr),
                 "numerics.spacing_lc": tidy(s["spacing_lc"] * a0_factor, 4),
                 "numerics.perturbation": float(tilt), "run.fed_length_lc": fed_fr,
                 "run.frames": int(math.ceil(s["frames_per_lc"] * fed_fr)), **keys, **extra}
            if dt_factor != 1:
                a["numerics.dt"] = dt_for(assign_keys(base, a), dt_factor)
            out.append(a)
    return out


def _grid(froudes: list[float], mus: list[float]) -> list[tuple[float, float]]:
    return [(float(fr), float(mu)) for fr in froudes for mu in mus]


def plan(s: dict[str, Any]) -> list[tuple[str, str, list[dict[str, Any]]]]:
    """(part, label, assignments) of every family, in the order they run: the parts that
    decide the question first, the costly checks last."""
    ref = {"numerics.method": "reference"}
    ours = "defaults, " + resolve_method(s["method"])
    lit = {**ref, **literal_assign()}
    grid = _grid(s["froudes"], s["viscosity_ratios"])
    one = s["realisations"][:1]
    opt = dict(tilts=one, fed=s["option_fed_length_lc"])
    opt_grid = _grid([s["option_froude"]], s["option_viscosity_ratios"])
    fine = [p for p in _grid(s["froudes"], sorted({*s["viscosity_ratios"],
                                                   *(m for _, m in s["high_cases"])}))
            if p[1] <= s["a0_half_max_ratio"]]
    parts = [("literal", "paper-literal, reference", _assigns(s, "literal", lit, grid)),
             ("ours", ours, _assigns(s, "ours", {}, grid)),
             ("ours-high", ours, _assigns(s, "ours", {}, [tuple(p) for p in s["high_cases"]],
                                          tilts=s["high_realisations"])),
             ("options", "defaults, reference", _assigns(s, "literal", ref, opt_grid, **opt))]
    for name in s["options_alone"]:
        value = next(iter(LITERAL_OPTIONS[name].values()))
        parts.append((f"option-{name}", f"defaults + {name} = {value}, reference",
                      _assigns(s, "literal", {**ref, **LITERAL_OPTIONS[name]}, opt_grid,
                               **opt)))
    dt_grid = _grid([s["option_froude"]], s["dt_half_viscosity_ratios"])
    parts += [
        ("literal-dthalf", "paper-literal, reference",
         _assigns(s, "literal", lit, dt_grid, dt_factor=0.5, tilts=one)),
        # the fast speed first, as a part of its own (a quarter of the slow one's cost)
        ("literal-a0half", "paper-literal, reference",
         _assigns(s, "literal", lit, _grid([max(s["froudes"])], s["viscosity_ratios"]),
                  a0_factor=0.5, tilts=one)),
        ("literal-slow-a0half", "paper-literal, reference",
         _assigns(s, "literal", lit, _grid([f for f in s["froudes"] if f != max(s["froudes"])],
                                           s["viscosity_ratios"]), a0_factor=0.5, tilts=one)),
        ("ours-a0half", ours, _assigns(s, "ours", {}, fine, a0_factor=0.5, tilts=one)),
        # the costliest last: dt falls as 1/mu (the explicit bending kicks' viscous limit)
        ("ours-limit", ours, _assigns(s, "ours", {}, [tuple(p) for p in s["limit_cases"]],
                                      tilts=s["high_realisations"]))]
    return [p for p in parts if p[0] in s["parts"]
            or (p[0].startswith("option-") and "option" in s["parts"])]


def _key(c: Case, label: str, part: str) -> tuple:
    """Cases that differ in their realisation alone share a key (one row)."""
    return (label, float(c.assign["sheet.viscosity_ratio"]), float(c.assign["feed.froude"]),
            VARIANTS.get(part.split("-")[-1], "a0"))


def rows_of(groups: dict[tuple, list[Case]], s: dict[str, Any]
            ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """One row per case of a family (its realisations pooled), and the details of each."""
    rows, details = [], []
    for key, cs in groups.items():
        label, mu, fr, variant = key
        ok = [c for c in cs if c.ok]
        st = pooled_fold_stats(ok, s["skip_folds"])
        num = ok[0].numerics() if ok else cs[0].numerics()
        rows.append({"options": label, "viscosity_ratio": mu, "froude": fr,
                     "spacing_lc": num.get("spacing_lc"), "dt": num.get("dt"),
                     "n_realisations": len(ok), "fold_length_lc": st["fold_length_lc"],
                     "fold_length_se_lc": st["fold_length_se_lc"],
                     "fold_width_lc": st["fold_width_lc"],
                     "fold_height_lc": st["fold_height_lc"], "morphology": st["morphology"],
                     "steady": bool(ok) and all(c.steady.get("reached") for c in ok)})
        details.append({"variant": variant, "n_folds": st["n"], "fold_length_std_lc": st["fold_length_std_lc"],
                        "morphology_counts": st["morphology_counts"],
                        "viscous_number": _viscous_number(ok[0], st) if ok else None,
                        "cases_failed": [c.row.get("id") for c in cs if not c.ok],
                        "max_bending_angle_deg": max(
                            (c.summary.get("stats", {}).get("max_bending_angle_deg") or 0
                             for c in ok), default=None)})
    return rows, details


def _viscous_number(c: Case, st: dict[str, Any]) -> float | None:
    """Vi = mu V0 / (E l_f) at the measured l_f."""
    d = c.summary.get("derived", {})
    p = c.summary.get("parameters", {})
    try:
        mu = d["viscosity_ratio"] * d["viscosity_scale"]
        return mu * p["feed"]["speed"] / (p["sheet"]["youngs_modulus"] *
                                          st["fold_length_lc"] * c.l_c)
    except (KeyError, TypeError, ZeroDivisionError):
        return None


def trends(rows: list[dict[str, Any]], details: list[dict[str, Any]], s: dict[str, Any]
           ) -> list[dict[str, Any]]:
    """Per family (options, speed, numerics variant): l_f at each viscosity against mu = 0,
    the relative change, its standard error and the difference in standard errors."""
    fam: dict[tuple, dict[float, dict[str, Any]]] = {}
    for r, d in zip(rows, details):
        if r["fold_length_lc"] is not None:
            fam.setdefault((r["options"], r["froude"], d["variant"]), {})[
                r["viscosity_ratio"]] = r
    out = []
    for (label, fr, variant), by in fam.items():
        if 0.0 not in by:
            continue
        lo = by[0.0]
        for mu in sorted(m for m in by if m > 0):
            hi = by[mu]
            d = hi["fold_length_lc"] - lo["fold_length_lc"]
            ses = (lo["fold_length_se_lc"], hi["fold_length_se_lc"])
            se = math.hypot(*ses) if None not in ses else None  # None: under 2 folds
            z = d / se if se else None
            out.append({"options": label, "froude": fr, "variant": variant,
                        "viscosity_ratio": mu, "fold_length_zero_lc": lo["fold_length_lc"],
                        "fold_length_lc": hi["fold_length_lc"],
                        "change": d / lo["fold_length_lc"],
                        "change_se": None if se is None else se / lo["fold_length_lc"],
                        "in_standard_errors": z,
                        "trend": z is not None and abs(z) >= s["trend_se"]})
    return out


def run(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    groups: dict[tuple, list[Case]] = {}
    for part, label, assigns in plan(s):
        for c in ctx.run_cases(part, _base(s), assigns):
            groups.setdefault(_key(c, label, part), []).append(c)
    if ctx.dry:
        return {}
    # the touchdown-bounded folds too: what `sheetfold run` reports (a bounce that lands
    # twice on one side starts a new fold there), beside the alternating folds the paper means
    groups.update({(f"{k[0]}{TOUCHDOWN}", *k[1:]): [replace(c, definition="touchdown")
                                                    for c in cs]
                   for k, cs in list(groups.items())})
    rows, details = rows_of(groups, s)
    tr = trends(rows, details, s)
    from .viscosity_report import comparison, conclusion  # the words, apart from the runs

    return {"conclusion": conclusion(rows, tr, s, details), "rows": rows, "row_details": details,
            "trends": tr, "means_over": f"every complete fold from index {s['skip_folds']} "
            "on, pooled over the realisations, whether or not the runs met the steady "
            "criterion (`steady`: all did); folds alternate sides (the studies' definition, "
            f"half a period of the pattern) except in the rows labelled '{TOUCHDOWN[2:]}' "
            "(a new fold at every touchdown, as `sheetfold run` reports them)",
            "cases": [{k: v for k, v in c.compact().items() if k in CASE_KEYS}
                      for key, cs in groups.items() for c in cs
                      if not key[0].endswith(TOUCHDOWN)],
            "comparison": comparison(tr, s)}


STUDY = Study(
    "viscosity", "Does viscosity shorten the fold? Paper-literal options vs our defaults",
    "Figs. 6, 8",
    defaults={
        # 0, 500, 1000, 2000 Pa s for the paper-like sheet (mu_* = 270 Pa s)
        "viscosity_ratios": [0.0, 1.85, 3.7, 7.4], "froudes": [0.5, 1.5],
        "realisations": [0.001, 0.0025, 0.004], "spacing_lc": 0.1, "fed_length_lc": 40.0,
        "frames_per_lc": 25.0, "skip_folds": 2, "trend_se": 3.0,
        # at Fr = 0.5 our defaults' folds (8 l_c) leave no complete fold after the start-up
        # in 30 l_c (measured); at 1.5 (3.8 l_c) about six, at a third of the cost
        "option_froude": 1.5, "option_viscosity_ratios": [0.0, 7.4],
        "option_fed_length_lc": 30.0, "options_alone": list(LITERAL_OPTIONS),
        "dt_half_viscosity_ratios": [0.0, 7.4],
        # [Fr, mu/mu_*]: 2e4, 2e5 Pa s at both speeds, 2e6 Pa s (Vi ~ 0.1) at the fast one;
        # 1e7 Pa s (Vi ~ 0.6) last: at dt ~ 1e-7 s it costs more than the rest together
        "high_cases": [[0.5, 74.0], [0.5, 740.0], [1.5, 74.0], [1.5, 740.0], [1.5, 7400.0]],
        "limit_cases": [[1.5, 37000.0]],
        # their realisations: one left a -21 % shortening at 1e7 Pa s at 1.9 SE (4 folds)
        "high_realisations": [0.001, 0.0025, 0.004],
        "a0_half_max_ratio": 7.4,
        "method": "auto", "ours_folds": 8, "guess_phi": 4.5, "guess_gravitational_lc": 8.5,
        "startup_lc": 10.0, "steady_folds": 4, "until": "length",
        "contact_stiffness_factor": 1000.0, "height_lc": paper.HEIGHT_LC,
        "fold_definition": "alternating",
        # the parts run for results/viscosity.json; not yet run (add them with --set
        # viscosity.parts=[...]): "literal-slow-a0half", "ours-a0half", "ours-limit"
        "parts": ["literal", "ours", "ours-high", "options", "option", "literal-dthalf",
                  "literal-a0half"]},
    quick={"viscosity_ratios": [0.0, 7.4], "froudes": [1.5], "realisations": [0.001],
           "fed_length_lc": 12.0, "option_fed_length_lc": 12.0, "frames_per_lc": 12.0,
           "skip_folds": 1, "contact_stiffness_factor": 10.0, "spacing_lc": 0.13,
           "option_froude": 1.5, "options_alone": ["feed_boundary", "contact_damping_ratio"],
           "dt_half_viscosity_ratios": [0.0], "high_cases": [[1.5, 74.0]], "limit_cases": [],
           "high_realisations": [0.001],
           "a0_half_max_ratio": 0.0, "ours_folds": 4, "startup_lc": 4.0, "steady_folds": 3},
    run=run, plot=plot_viscosity)
