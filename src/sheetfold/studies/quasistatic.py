"""Study ``quasistatic`` (Figs. 2-3): the first fold of slowly fed sheets (curves 1-6) and the
slopes of w_f, h_f against l_c over four Young's moduli, with variants of the numerics and
of each modelling option on one sheet."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import fits, paper
from .cases import Case
from .common import compare, dt_for, rel, round_shape, sim_base
from .figures import plot_quasistatic
from .study import Context, Study

#: the widths (and height) of the first fold's closed loop, by definition
QS_DEFINITIONS = {
    "width_centre_lc": "far end to the midpoint of the fold's two footprints (the fold "
                       "analysis' w_f; the pattern's half-width in periodic folding)",
    "width_feed_lc": "far end to the feed line x = 0",
    "width_loop_lc": "far end to the closing footprint (the closed loop alone)",
    "span_lc": "x extent of the fold's sheet",
    "height_lc": "highest point of the fold",
}
#: the keys of a steady state, which a one-fold run does not have
STEADY_KEYS = ("morphology", "n_folds", "reached", "steady_from_fold", "contact_length_lc")


def case_base(s: dict[str, Any], youngs_modulus: float) -> dict[str, Any]:
    """The run dict of a quasistatic case: no viscosity, numerical damping by rate or per
    step (setting ``damping``), dt ``dt_factor`` x the automatic one."""
    run = sim_base({**s, "youngs_modulus": youngs_modulus, "viscosity_ratio": 0.0},
                   viscosity_ratio=0.0)
    num = run["numerics"]
    del num["numerical_damping"]
    if s["damping"] == "rate":
        num["numerical_damping_rate"] = s["damping_rate"]
    else:
        num["numerical_damping"] = s["damping_per_step"]
    run["numerics"]["dt"] = dt_for(run, s["dt_factor"])
    return run


def fed_at(case: Case, t: float) -> float:
    """Sheet fed by time ``t`` of a case (the start-up ramp included)."""
    from .. import config
    from ..feeding import fed_length_at

    return fed_length_at(config.from_saved(case.summary["parameters"]), t)


def _events(case: Case, frames: list, times: np.ndarray, t_close: float, closing: int | None
            ) -> tuple[dict[str, int], list[float]]:
    """The frames of Fig. 2's curves 1-6 (see :func:`first_fold`) and the x spread of every
    frame up to the closing touchdown."""
    from ..analysis.folds import CONTACT_HEIGHT_LC

    l_c = case.l_c
    a0 = float(case.summary["parameters"]["numerics"]["spacing"])
    events: dict[str, int] = {}
    spread = []
    for k, (t, pos) in enumerate(frames):
        if t > t_close:
            break
        x = pos[:, 0] / l_c
        y = pos[:, 1] / l_c
        if "1" not in events and np.abs(x).max() > 0.1:
            events["1"] = k
        on = y < CONTACT_HEIGHT_LC
        n_on = int(np.argmax(~on)) if not on.all() else len(on)
        if "2" not in events and (n_on - 1) * a0 / l_c >= 0.3:
            events["2"] = k
        spread.append(float(np.abs(x).max()))
    if spread:
        events["3"] = int(np.argmax(spread))
    if closing is not None:
        k5 = int(np.searchsorted(times, t_close - 1e-12))
        k5 = min(k5, len(frames) - 1)
        events["5"] = k5
        events["4"] = int(round(0.5 * (events.get("3", 0) + k5)))
        events["6"] = len(frames) - 1
    return events, spread


def closing_touchdown(summ: dict[str, Any]) -> tuple[float, int | None]:
    """(time, particle) of the touchdown that closes the first fold (inf, None: none).

    With self-contact the descending sheet lands on the lower layer, not on the ground: the
    fold analysis' touchdowns on the pile (``folds.pile``) are the ones to read then."""
    log = summ["folds"].get("pile") or summ["folds"]
    times, particles = log["touchdown_times"], log["touchdown_particles"]
    return (float(times[0]), int(particles[0])) if particles else (math.inf, None)


def contact_line_at_feed(frames: list, k5: int, closing: int, distance: float) -> int | None:
    """With self-contact, the first frame from the closing on where sheet laid after the
    closing particle lies on the ground itself (below half the contact distance): the
    upper layer can reach the ground only past the lower layer's free end, which lies at
    the feed plane, so its contact with the lower layer (the paper's self-contact line)
    has moved back to the feed plane: Fig. 2's curve 6.  None if it never does."""
    for k in range(k5, len(frames)):
        if (frames[k][1][closing + 1:, 1] < 0.5 * distance).any():
            return k
    return None


def _loop_geometry(case: Case, frames: list, events: dict[str, int], closing: int
                   ) -> dict[str, dict[str, Any]]:
    """The closed loop's widths, height and contact at curves 5 and 6."""
    from ..analysis.folds import fold_geometry

    a0 = float(case.summary["parameters"]["numerics"]["spacing"])
    fp = (float(frames[0][1][0, 0]), float(frames[events["5"]][1][closing, 0]))
    defs: dict[str, dict[str, Any]] = {}
    for c in ("5", "6"):
        g = fold_geometry(frames[events[c]][1], 0, closing, a0, case.l_c, footprints=fp)
        defs[c] = {"width_centre_lc": g["fold_width_lc"], "width_feed_lc": g["width_from_feed_lc"],
                   "width_loop_lc": g["loop_width_lc"], "span_lc": g["span_lc"],
                   "height_lc": g["fold_height_lc"], "contact_length_lc": g["contact_length_lc"],
                   "morphology": g["morphology"]}
    return {"curve5": defs["5"], "curve6": defs["6"],
            "footprints_lc": [fp[0] / case.l_c, fp[1] / case.l_c]}


def first_fold(case: Case) -> dict[str, Any]:
    """The first fold of a quasistatic run: Fig. 2's curves and w_f, h_f by every definition.

    Curve 1: the first frame with visible sideways buckling (|x| > 0.1 l_c); 2: the sheet
    first lies tangent on the ground (>= 0.3 l_c of it below the contact height); 3: the
    widest spread before the fold closes; 5: the descending sheet reaches the ground again
    (the touchdown that closes the fold; in the paper it touches itself, which, the lower
    layer lying on the ground, is the same height to within the thickness); 4: midway in
    time between 3 and 5; 6: the last frame, the closed loop settled (without self-contact
    the paper's self-contact line cannot slide back to the feed plane; see REPRODUCTION.md).
    With self-contact (``sheet.self_contact``) 5 is the touchdown on the lower layer and 6
    the frame where that contact has moved back to the feed plane
    (:func:`contact_line_at_feed`; ``contact_line_at_feed`` False: never, 6 the last
    frame).  Widths of the loop (particles 0 .. closing particle):
    ``centre`` from the midpoint of the two footprints (the fold analysis' w_f), ``feed``
    from the feed line, ``loop`` from the closing footprint, ``span`` the x extent.
    """
    summ = case.summary
    l_c = case.l_c
    num = summ["parameters"]["numerics"]
    dt = float(summ["stats"]["dt"])
    out: dict[str, Any] = {"l_c": l_c,
                           "damping_rate": num["numerical_damping_rate"]
                           or num["numerical_damping"] / dt}
    traj = case.trajectory()
    times = traj.time
    frames = list(traj.frames())
    t_close, closing = closing_touchdown(summ)
    out["closed"] = closing is not None
    events, spread = _events(case, frames, times, t_close, closing)
    pile = summ["folds"].get("pile")
    if pile and closing is not None:  # self-contact: curve 6 is the contact line's return
        k6 = contact_line_at_feed(frames, events["5"], closing, pile["contact_distance"])
        out["contact_line_at_feed"] = k6 is not None
        events["6"] = k6 if k6 is not None else len(frames) - 1
    out["events"] = {c: {"frame": k, "time": float(times[k]),
                         "fed_length_lc": fed_at(case, float(times[k])) / l_c}
                     for c, k in sorted(events.items())}
    out["shapes"] = {c: round_shape(frames[k][1], l_c) for c, k in sorted(events.items())}
    out["spread_max_lc"] = max(spread) if spread else None
    if closing is None:
        out["fold_length_lc"] = None
        return out
    loop = _loop_geometry(case, frames, events, closing)
    out["curve5"], out["curve6"] = loop["curve5"], loop["curve6"]
    out["fold_length_lc"] = closing * float(num["spacing"]) / l_c
    out["footprints_lc"] = loop["footprints_lc"]
    out["touchdown_time"] = t_close
    out["fed_at_close_lc"] = fed_at(case, t_close) / l_c
    out["fed_after_close_lc"] = summ["stats"]["fed_length"] / l_c - out["fed_at_close_lc"]
    folds_list = summ["folds"].get("list", [])
    if folds_list:
        f0 = folds_list[0]
        out["window_mean"] = {"width_centre_lc": f0["fold_width_lc"],
                              "height_lc": f0["fold_height_lc"]}
    return out


def _record(c: Case) -> dict[str, Any]:
    """A quasistatic case's record: the case without the steady-state keys (one fold only)
    and its first fold."""
    d = c.compact()
    for k in list(d):
        if k.startswith("fold_") or k in STEADY_KEYS:
            d.pop(k)
    return {**d, **(first_fold(c) if c.ok else {"closed": False})}


def option_variants() -> dict[str, dict[str, Any]]:
    """Each modelling option at its other value(s) than the package default."""
    from ..forces.contact import Ground
    from ..params import OPTION_CHOICES

    out: dict[str, dict[str, Any]] = {}
    for name, (choices, paper_value, default) in OPTION_CHOICES.items():
        for c in choices:
            if c != default:
                out[f"{name} = {c}" + (" (paper)" if c == paper_value else "")] = {
                    f"numerics.{name}": c}
    if Ground().contact_damping_ratio != 0:
        out["contact_damping_ratio = 0 (paper)"] = {"numerics.contact_damping_ratio": 0.0}
    return out


def _fits(closed: list[dict[str, Any]]) -> dict[str, Any]:
    """Every width and the height at curves 6 and 5 [mm] against l_c [mm]: through the
    origin and a free line."""
    l_c_mm = np.array([1e3 * r["l_c"] for r in closed])
    out: dict[str, Any] = {}
    for when in ("curve6", "curve5"):
        for key in ("width_centre_lc", "width_feed_lc", "width_loop_lc", "span_lc", "height_lc"):
            y = np.array([r[when][key] * 1e3 * r["l_c"] for r in closed])
            out[f"{when}.{key}"] = {"proportional": fits.fit_proportional(l_c_mm, y),
                                    "line": fits.fit_line(l_c_mm, y)}
    return out


def _slope(fits_out: dict[str, Any], name: str) -> float | None:
    return fits_out[name]["proportional"]["slope"]


def _fit_comparison(fits_out: dict[str, Any]) -> list[dict[str, Any]]:
    """The slopes against the paper's w_f, h_f (and Mahadevan & Keller's, MK)."""
    main_w, main_h = _slope(fits_out, "curve6.width_centre_lc"), _slope(fits_out,
                                                                         "curve6.height_lc")
    rows = [
        compare("w_f / l_c (curve 6 equivalent, centre-line width)", main_w,
                paper.QUASISTATIC_WIDTH_LC, f"MK {paper.MK_WIDTH_LC}: "
                f"{100 * rel(main_w, paper.MK_WIDTH_LC):+.2f} %", target="3 %",
                passed=abs(rel(main_w, paper.QUASISTATIC_WIDTH_LC)) < 0.03),
        compare("h_f / l_c (curve 6 equivalent)", main_h, paper.QUASISTATIC_HEIGHT_LC,
                f"MK {paper.MK_HEIGHT_LC}: {100 * rel(main_h, paper.MK_HEIGHT_LC):+.2f} %",
                target="1 %", passed=abs(rel(main_h, paper.QUASISTATIC_HEIGHT_LC)) < 0.01)]
    for key in ("width_feed_lc", "width_loop_lc", "span_lc"):
        for when in ("curve6", "curve5"):
            v = _slope(fits_out, f"{when}.{key}")
            rows.append(compare(f"w_f / l_c variant: {key} at {when}", v,
                                paper.QUASISTATIC_WIDTH_LC,
                                f"MK {100 * rel(v, paper.MK_WIDTH_LC):+.2f} %"))
    v = _slope(fits_out, "curve5.height_lc")
    rows.append(compare("h_f / l_c at curve 5 (closing touchdown)", v,
                        paper.QUASISTATIC_HEIGHT_LC,
                        f"MK {100 * rel(v, paper.MK_HEIGHT_LC):+.2f} %"))
    return rows


def _variant_comparison(name: str, v: dict[str, Any]) -> dict[str, Any]:
    """A variant's first-fold w_f against the paper's, or why it has none."""
    if v.get("closed"):
        line = ""
        if "contact_line_at_feed" in v:  # self-contact: where curve 6 is
            line = (f"; self-contact line at the feed plane at {v['events']['6']['fed_length_lc']:.2f}"
                    " l_c fed" if v["contact_line_at_feed"] else
                    "; the self-contact line never reached the feed plane: curve 6 is the last frame")
        return compare(f"variant {name}: w_f (centre, curve 6)",
                       v["curve6"]["width_centre_lc"], paper.QUASISTATIC_WIDTH_LC,
                       f"h_f {v['curve6']['height_lc']:.4f}; MK w "
                       f"{100 * rel(v['curve6']['width_centre_lc'], paper.MK_WIDTH_LC):+.2f} %"
                       + line)
    if v.get("status") != "completed":
        return compare(f"variant {name}: w_f", None, paper.QUASISTATIC_WIDTH_LC,
                       f"case {v.get('status')} after {v.get('fed_length_lc') or 0:.2f} l_c: "
                       f"{v.get('error') or v.get('stop')}")
    return compare(f"variant {name}: w_f", None, paper.QUASISTATIC_WIDTH_LC,
                   "no closed fold within the fed length "
                   f"({v.get('fed_length_lc') or 0:.1f} l_c)")


def _run_cases(ctx: Context) -> tuple[list[Case], dict[str, Case]]:
    """The cases over the moduli and the variants' cases."""
    s = ctx.settings
    assigns = [{"sheet.youngs_modulus": float(E)} for E in s["youngs_moduli"]]
    # dt_factor != 1 makes dt a number, which depends on the modulus: one per case then
    if s["dt_factor"] != 1:
        for a in assigns:
            a["numerics.dt"] = dt_for(case_base(s, a["sheet.youngs_modulus"]), s["dt_factor"])
    cases = ctx.run_cases("lc", case_base(s, s["youngs_moduli"][0]), assigns)
    variants = s["variants"]
    vlist = ctx.run_cases("variant", case_base(s, s["variant_youngs_modulus"]),
                          [dict(a) for a in variants.values()])
    return cases, dict(zip(variants, vlist))


def run(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    cases, vcases = _run_cases(ctx)
    if ctx.dry:
        return {}
    rows = []
    for c in cases:
        d = _record(c)
        d["youngs_modulus"] = c.assign["sheet.youngs_modulus"]
        rows.append(d)
    fits_out = _fits([r for r in rows if r.get("closed")])
    main_w, main_h = _slope(fits_out, "curve6.width_centre_lc"), _slope(fits_out,
                                                                         "curve6.height_lc")
    vrows = {}
    for name, c in vcases.items():
        d = _record(c)
        d.pop("shapes", None)
        vrows[name] = {"set": s["variants"][name], **d}
    comparison = _fit_comparison(fits_out) if main_w is not None else []
    comparison += [_variant_comparison(name, v) for name, v in vrows.items()]
    return {
        "fold_width_lc": main_w, "fold_height_lc": main_h,
        "definition": "curve 6 equivalent: the first fold's closed loop, settled, at the end of "
                      "the run; w_f from the midpoint of its footprints (fold analysis w_f), "
                      "h_f its highest point; slopes of w_f, h_f [mm] against l_c [mm] through "
                      "the origin",
        "definitions": QS_DEFINITIONS,
        "fits": fits_out, "runs": rows, "variants": vrows,
        "paper": {"fold_width_lc": paper.QUASISTATIC_WIDTH_LC,
                  "fold_height_lc": paper.QUASISTATIC_HEIGHT_LC,
                  "mk_fold_width_lc": paper.MK_WIDTH_LC, "mk_fold_height_lc": paper.MK_HEIGHT_LC},
        "comparison": comparison,
    }


STUDY = Study(
    "quasistatic", "Quasistatic first fold (curves 1-6) and w_f, h_f vs l_c", "Figs. 2-3",
    defaults={"froude": paper.QUASISTATIC_FROUDE, "height_lc": paper.HEIGHT_LC,
              "spacing_lc": 0.1, "contact_stiffness_factor": 1000.0, "dt_factor": 1.0,
              "method": "auto", "damping": "rate", "damping_rate": 20.0,
              "damping_per_step": paper.QUASISTATIC_LAMBDA,
              "youngs_moduli": [100e6, 200e6, 400e6, 600e6], "thickness": 100e-6,
              "density": 400.0, "fed_length_lc": 12.0, "frames": 600,
              "variant_youngs_modulus": 300e6,
              "variants": {
                  "reference method": {"numerics.method": "reference"},
                  "lambda = 0.001/step, reference method, k_c = 10 k_a (drag 1.7e3/s)": {
                      "numerics.method": "reference", "numerics.numerical_damping": 0.001,
                      "numerics.contact_stiffness_factor": 10.0},
                  "lambda = 0.001/step with the fast method (drag lambda/dt = 50/s)": {
                      "numerics.numerical_damping": 0.001},
                  "damping rate 5/s": {"numerics.numerical_damping_rate": 5.0},
                  "damping rate 100/s": {"numerics.numerical_damping_rate": 100.0},
                  "damping rate 300/s": {"numerics.numerical_damping_rate": 300.0},
                  "Fr = 0.005": {"feed.froude": 0.005},
                  "Fr = 0.02": {"feed.froude": 0.02},
                  "Fr = 0.05": {"feed.froude": 0.05},
                  "a0 = 0.05 l_c": {"numerics.spacing_lc": 0.05},
                  "k_c = 100 k_a": {"numerics.contact_stiffness_factor": 100.0},
                  "H = 12 l_c": {"feed.height_lc": 12.0},
                  **option_variants(),
                  # the paper's curves 5-6 with the layers touching (docs/ground.md)
                  "self-contact, frictionless layers": {"sheet.self_contact": True},
                  "self-contact, self_friction = 1 (as on the ground)": {
                      "sheet.self_contact": True, "sheet.self_friction": 1.0}}},
    quick={"froude": 0.1, "spacing_lc": 0.13, "contact_stiffness_factor": 10.0,
           "youngs_moduli": [200e6, 400e6], "fed_length_lc": 10.0, "frames": 60,
           "variants": {"k_c = 20 k_a": {"numerics.contact_stiffness_factor": 20.0}}},
    run=run, plot=plot_quasistatic)
