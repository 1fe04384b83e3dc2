"""Study ``dynamic`` (Figs. 4-5): the paper's dynamic case, its first fold and steady state,
checked against the reference integrator."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from . import paper
from .cases import Case
from .common import compare, dt_for, rel, resolve_method, round_shape, sim_base
from .figures import plot_dynamic
from .study import Context, Study

#: the steady fold's numbers a study JSON keeps
STEADY_KEYS = ("fold_length_lc", "fold_width_lc", "fold_height_lc", "morphology",
               "fold_length_std_lc", "fold_width_std_lc", "fold_height_std_lc", "n_folds",
               "reached", "steady_from_fold", "contact_length_lc", "morphology_counts")
METRICS = ("fold_length_lc", "fold_width_lc", "fold_height_lc")


def case_run(s: dict[str, Any], froude: float, viscosity_ratio: float, fed: float,
             spacing_lc: float, dt_factor: float, frames_per_lc: float) -> dict[str, Any]:
    """The run dict of a dynamic case (also the convergence study's cases)."""
    run = sim_base({**s, "spacing_lc": spacing_lc}, froude=froude,
                   viscosity_ratio=viscosity_ratio, fed_length_lc=fed,
                   frames=int(math.ceil(frames_per_lc * fed)))
    run["numerics"]["dt"] = dt_for(run, dt_factor)
    return run


def study_run(s: dict[str, Any]) -> dict[str, Any]:
    """The run dict of this study's case from its settings (the geometry study reads it)."""
    return case_run(s, s["froude"], s["viscosity_ratio"], s["fed_length_lc"], s["spacing_lc"],
                    s["dt_factor"], s["frames_per_lc"])


def steady_numbers(case: Case) -> dict[str, Any]:
    st = case.steady
    return {k: st.get(k) for k in STEADY_KEYS}


def _fold_table(case: Case) -> list[dict[str, Any]]:
    return [{k: f.get(k) for k in ("index", "side_name", "fold_length_lc", "fold_width_lc",
                                   "fold_height_lc", "contact_length_lc", "morphology",
                                   "complete", "touchdown_time")}
            for f in case.folds(complete=False, skip=0)]


def _snapshots(case: Case, n: int) -> dict[str, Any]:
    """Fig. 4: n frames from the start to the first fold's closing; Fig. 5: the last frame."""
    summ = case.summary
    l_c = case.l_c
    traj = case.trajectory()
    td = summ["folds"]["touchdown_times"]
    t_close = float(td[0]) if td else float(traj.time[-1])
    k_close = min(int(np.searchsorted(traj.time, t_close - 1e-12)), len(traj.time) - 1)
    ks = sorted(set(int(round(v)) for v in np.linspace(0, k_close, n)))
    frames = dict((k, p) for k, (t, p) in zip(ks, traj.frames(ks)))
    first = [{"time": float(traj.time[k]), "shape": round_shape(frames[k], l_c)} for k in ks]
    _, last = next(iter(traj.frames([len(traj.time) - 1])))
    return {"first_fold": first, "steady": {"time": float(traj.time[-1]),
                                            "shape": round_shape(last, l_c)}}


def _reference_check(res: dict[str, Any], ref: Case, tolerance: float) -> dict[str, Any]:
    """How far the study's method is from the reference on the same case: relative and in
    standard errors of the difference of the steady means."""
    r = steady_numbers(ref)
    agree = {k: rel(res[k], r[k]) for k in METRICS}
    se = {}
    for k in METRICS:
        sk = k.replace("_lc", "_std_lc")
        try:
            se[k] = (res[k] - r[k]) / math.sqrt(res[sk] ** 2 / res["n_folds"]
                                                + r[sk] ** 2 / r["n_folds"])
        except (TypeError, ZeroDivisionError):
            se[k] = None
    return {"reference": r, "relative_difference": agree,
            "difference_in_standard_errors": se,
            "agrees": all(v is not None and abs(v) < tolerance for v in agree.values())
            and r["morphology"] == res["morphology"],
            "tolerance": tolerance, "case": ref.compact()}


def _comparison(res: dict[str, Any]) -> list[dict[str, Any]]:
    lf = res["fold_length_lc"]
    return [
        compare("w_f / l_c vs Eq. 15 at our l_f", res["fold_width_lc"],
                paper.eq15(lf) if lf else None, "Eq. 15 evaluated at our l_f"),
        compare("h_f / l_c vs the ~0.9 l_c plateau (line contact)", res["fold_height_lc"],
                paper.HEIGHT_PLATEAU_LC, "Sec. III E: h_f stays at the quasistatic ~0.9 l_c"),
        compare("morphology", res["morphology"], "line",
                "Fig. 5 shows a line-contact steady fold at these parameters"),
        compare("l_f / l_c", lf, None, "the paper gives no number for this case"),
    ]


def run(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    case_dict = study_run(s)
    case = ctx.run_cases("case", case_dict, [{}])[0]
    ref = None
    if s["check_reference"] and resolve_method(s["method"]) != "reference":
        rrun = json.loads(json.dumps(case_dict))
        rrun["numerics"]["method"] = "reference"
        ref = ctx.run_cases("reference", rrun, [{}])[0]
    if ctx.dry:
        return {}
    if not case.ok:
        raise RuntimeError(f"the dynamic case {case.row.get('id')} {case.row.get('status')}: "
                           f"{case.row.get('error')}")
    res = steady_numbers(case)
    raw = case.summary.get("steady") or {}
    out = {**res, "fold_definition": s["fold_definition"],
           "touchdown_definition": {k: raw.get(k) for k in (
               "fold_length_lc", "fold_width_lc", "fold_height_lc", "fold_length_std_lc",
               "morphology", "n_folds", "reached")},
           "case": case.compact(), "folds": _fold_table(case),
           "shapes": _snapshots(case, s["snapshots"]), "comparison": _comparison(res),
           "paper": {"froude": paper.DYNAMIC_FROUDE, "viscosity_ratio": paper.DYNAMIC_VISCOSITY_RATIO,
                     "height_lc": paper.HEIGHT_LC}}
    if ref is not None:
        out["reference_check"] = _reference_check(res, ref, s["agreement"])
    return out


STUDY = Study(
    "dynamic", "The dynamic case: first fold and steady state", "Figs. 4-5",
    defaults={"froude": paper.DYNAMIC_FROUDE, "viscosity_ratio": paper.DYNAMIC_VISCOSITY_RATIO,
              "height_lc": paper.HEIGHT_LC, "spacing_lc": 0.1,
              "contact_stiffness_factor": 1000.0, "dt_factor": 1.0, "method": "auto",
              "fed_length_lc": 100.0, "frames_per_lc": 12.0, "snapshots": 6,
              "fold_definition": "alternating", "check_reference": True, "agreement": 0.02},
    quick={"spacing_lc": 0.13, "contact_stiffness_factor": 10.0, "fed_length_lc": 22.0,
           "frames_per_lc": 6.0, "froude": 0.8},
    run=run, plot=plot_dynamic)
