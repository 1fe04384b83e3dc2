"""Study ``quasistatic-limit``: the first fold by the equilibrium-continuation method
(``numerics.method = "quasistatic"``, :mod:`sheetfold.statics`): w_f, h_f against a0 (with
the Richardson extrapolation a0 -> 0 at the measured order), the feed height H and the
sheet's slenderness l_c / h (extensibility), against Mahadevan & Keller's; Fig. 2's curves
1-6; and the dynamic runs of the study ``quasistatic`` (results/quasistatic.json) as their
feed speed falls (docs/quasistatic.md)."""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

from . import paper
from .common import rel, round_shape
from ..statics.path import STEPS_PER_PARTICLE
from .study import Context, Study

#: the paper's sheet (Table I, docs/paper-notes.md) without viscosity, fed slowly
BASE = {"sheet": {"youngs_modulus": 300e6, "thickness": 100e-6, "density": 400.0,
                  "viscosity": 0.0, "width": 1.0},
        "feed": {"height_lc": 9.0, "froude": 0.01},
        "numerics": {"method": "quasistatic", "spacing_lc": 0.1},
        "run": {"fed_length_lc": 9.0, "frames": 100}}
#: the first fold's widths and height reported per case (curve 6)
KEYS = ("width_from_feed_lc", "span_lc", "fold_width_lc", "loop_width_lc", "fold_height_lc")
#: the most points per stored curve (the figure's shapes; finer paths are thinned)
SHAPE_POINTS = 400
#: the dynamic study whose runs are compared, and its width and height at curve 6 that are
#: this method's w_f and h_f (far end to the feed line, highest point)
DYNAMIC_STUDY = "quasistatic"
DYNAMIC_KEYS = {"width_from_feed_lc": "width_feed_lc", "fold_height_lc": "height_lc"}


def youngs_for_slenderness(ratio: float) -> float:
    """E giving l_c / h = ``ratio`` for the base sheet: l_c^3 = E h^2 / (12 rho g)."""
    h, rho = BASE["sheet"]["thickness"], BASE["sheet"]["density"]
    return 12.0 * rho * 9.81 * h * ratio**3


def _thinned(pos: np.ndarray, l_c: float) -> list[list[float]]:
    step = max(1, -(-len(pos) // SHAPE_POINTS))
    keep = np.r_[np.arange(0, len(pos) - 1, step), len(pos) - 1]
    return round_shape(pos[keep], l_c)


def _snap(path, l_c: float) -> dict[str, Any] | None:
    """The largest snap of a path: where, after what step, how far, and the lowest
    eigenvalue of the last equilibrium before it (weight / l_c: zero at a limit point)."""
    if not path.jumps:
        return None
    j = max(path.jumps, key=lambda j: j["moved"])
    return {"fed_length_lc": j["fed"] / l_c, "moved_lc": j["moved"] / l_c,
            "step_a0": j["step"] / path.chain.a0, "lowest_eigenvalue": j["lowest_eigenvalue"]}


def _case(s: dict[str, Any], spacing: float, height: float, ratio: float | None, *,
          shapes: bool = False, steps_per_particle: int | None = None,
          perturbation: float | None = None) -> dict[str, Any]:
    """One path to ``settle_lc`` l_c past the first fold's closing: curve 6's widths and
    height, the closing, the path's bookkeeping (and the curves' shapes if ``shapes``)."""
    from .. import config
    from ..statics.run import follow_problem

    d = {k: dict(v) for k, v in BASE.items()}
    d["numerics"]["spacing_lc"] = spacing
    d["feed"]["height_lc"] = height
    d["run"]["fed_length_lc"] = s["max_fed_lc"]
    if ratio is not None:
        d["sheet"]["youngs_modulus"] = youngs_for_slenderness(ratio)
    if perturbation is not None:
        d["numerics"]["perturbation"] = perturbation
    problem = config.from_dict(d)
    start = time.monotonic()
    steps = steps_per_particle or STEPS_PER_PARTICLE
    path, frames, fold = follow_problem(problem, settle_lc=s["settle_lc"],
                                        steps_per_particle=steps)
    l_c = problem.derived.gravitobending_length
    row: dict[str, Any] = {"spacing_lc": spacing, "height_lc": height,
                           "steps_per_particle": steps,
                           "perturbation": problem.numerics.options.perturbation,
                           "slenderness": l_c / problem.sheet.thickness,
                           "youngs_modulus": problem.sheet.youngs_modulus,
                           "wall_seconds": time.monotonic() - start,
                           "particles": len(path.pos), "newton_iterations": path.newton,
                           "closed": fold["closed"], "snaps": len(path.jumps),
                           "largest_snap_lc": max((j["moved"] for j in path.jumps),
                                                  default=0.0) / l_c,
                           "largest_snap": _snap(path, l_c),
                           "max_residual_weights": path.residual,
                           "max_contact_ratio": path.max_contact_ratio,
                           "max_friction_ratio": path.max_friction_ratio}
    if fold["closed"]:
        row.update({k: fold["curve6"][k] for k in KEYS})
        row["width_from_feed_close_lc"] = fold["curve5"]["width_from_feed_lc"]
        row["fold_height_close_lc"] = fold["curve5"]["fold_height_lc"]
        row["fed_at_close_lc"] = fold["fed_at_close_lc"]
        row["closing_x_lc"] = fold["footprints_lc"][1]
        row["spread_max_lc"] = fold["curves"]["3"]["spread_lc"]
        row["fed_at_widest_lc"] = fold["curves"]["3"]["fed_length_lc"]
        row["curves_fed_lc"] = {c: v["fed_length_lc"] for c, v in fold["curves"].items()}
        if shapes:
            row["shapes"] = {c: _thinned(frames.pos[v["frame"]], l_c)
                             for c, v in fold["curves"].items()}
    return row


def extrapolate(a0: list[float], values: list[float]) -> dict[str, Any]:
    """a0 -> 0 from spacings halving: the order p measured from the three finest
    (log2 of the ratio of successive differences; None where they do not shrink
    monotonically) and the Richardson value at that order, v1 + (v1 - v2) / (2^p - 1); the
    first-order one from the two finest; ``value`` is the measured-order one where there
    is one, else the first-order one."""
    order = np.argsort(a0)
    x, v = np.asarray(a0, float)[order], np.asarray(values, float)[order]
    halving = bool(np.allclose(x[1:] / x[:-1], 2.0, rtol=1e-9))
    out: dict[str, Any] = {"finest_lc": float(x[0]), "finest": float(v[0]),
                           "halving": halving, "first_order": None, "order": None,
                           "measured_order": None}
    if len(v) < 2 or not halving:
        return out | {"value": None}
    out["first_order"] = float(2 * v[0] - v[1])
    if len(v) >= 3 and (v[1] - v[0]) * (v[2] - v[1]) > 0 and abs(v[2] - v[1]) > abs(v[1] - v[0]):
        p = float(np.log2((v[2] - v[1]) / (v[1] - v[0])))
        out["order"] = p
        out["measured_order"] = float(v[0] + (v[0] - v[1]) / (2.0**p - 1.0))
    out["value"] = out["measured_order"] if out["order"] is not None else out["first_order"]
    return out


#: the exponent of the extensibility's effect where three sheets do not measure one: the
#: strain under the sheet's own weight, rho g l_c / E = (h / l_c)^2 / 12
STRAIN_EXPONENT = 2.0


def extensibility(rows: list[dict[str, Any]], key: str) -> dict[str, Any]:
    """The effect of the sheet's extensibility on ``key``: ``direct``, each sheet's value
    over the most slender one's minus 1; the exponent q of w = w_inf + c (l_c/h)^-q measured
    from the three least slender sheets (None where their differences do not shrink
    monotonically; then ``STRAIN_EXPONENT`` is used), c by least squares against the most
    slender sheet, and ``at_most_slender``: the effect c (l_c/h)^-q / w_inf there."""
    pts = sorted((r["slenderness"], r[key]) for r in rows if r.get("closed"))
    if len(pts) < 2:
        return {}
    s_ref, w_ref = pts[-1]
    out: dict[str, Any] = {"points": [[s, w] for s, w in pts], "most_slender": s_ref,
                           "direct": {f"{s:g}": w / w_ref - 1.0 for s, w in pts[:-1]},
                           "exponent": None}
    q = None
    if len(pts) >= 4:  # three besides the reference
        (s1, w1), (s2, w2), (s3, w3) = pts[:3]
        d12, d23 = w1 - w2, w2 - w3
        if d12 * d23 > 0 and abs(d23) < abs(d12):
            def f(q):  # (w1 - w2) / (w2 - w3) for w = w_inf + c s^-q, minus the measured
                return (s1**-q - s2**-q) / (s2**-q - s3**-q) - d12 / d23

            lo, hi = 0.05, 8.0
            if f(lo) * f(hi) < 0:
                for _ in range(200):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
                q = 0.5 * (lo + hi)
    out["exponent"] = q
    used = STRAIN_EXPONENT if q is None else q
    basis = np.array([s**-used - s_ref**-used for s, _ in pts[:-1]])
    dw = np.array([w - w_ref for _, w in pts[:-1]])
    c = float(basis @ dw / (basis @ basis))
    w_inf = w_ref - c * s_ref**-used
    s_least, _ = pts[0]
    out.update({"exponent_used": used, "coefficient": c, "inextensible": w_inf,
                "at_most_slender": c * s_ref**-used / w_inf,
                "fit_residual": float(np.abs(dw - c * basis).max() / w_ref),
                # the least slender sheet's effect carried to the most slender one by the
                # strain scale: robust where the other sheets' effects are at the noise
                "scaled_by_strain": out["direct"][f"{s_least:g}"]
                * (s_least / s_ref) ** STRAIN_EXPONENT})
    return out


def _dynamic(ctx: Context) -> dict[str, Any]:
    """The dynamic runs of study ``quasistatic`` (read from its JSON next to this one, not
    rerun): curve 6's w_f (far end to the feed line) and h_f at each Froude number (at
    Fr = 0.01 the mean over its runs of four Young's moduli, all at H = 9 l_c, a0 = 0.1
    l_c, damping rate 20/s) and the linear extrapolation Fr -> 0 from the two smallest."""
    src = ctx.out / f"{DYNAMIC_STUDY}.json"
    if not src.exists():
        return {"source": str(src), "found": False}
    doc = json.loads(src.read_text())
    by_fr: dict[float, list[dict[str, Any]]] = {}
    for r in doc.get("runs", []):
        if r.get("closed"):
            by_fr.setdefault(r["froude"], []).append(r)
    for name, v in doc.get("variants", {}).items():
        if v.get("closed") and set(v.get("set", {})) - {"numerics.dt"} == {"feed.froude"}:
            by_fr.setdefault(v["froude"], []).append(v)
    rows = []
    for fr in sorted(by_fr):
        rs = by_fr[fr]
        row = {"froude": fr, "runs": len(rs), "method": rs[0].get("method"),
               "spacing_lc": rs[0].get("spacing_lc"), "fed_at_close_lc":
               float(np.mean([r["fed_at_close_lc"] for r in rs])),
               "closing_x_lc": float(np.mean([abs(r["footprints_lc"][1]) for r in rs]))}
        for ours, theirs in DYNAMIC_KEYS.items():
            vals = [r["curve6"][theirs] for r in rs]
            row[ours] = float(np.mean(vals))
            row[ours + "_range"] = [float(min(vals)), float(max(vals))]
        rows.append(row)
    out: dict[str, Any] = {"source": str(src.name), "found": True, "rows": rows}
    if len(rows) >= 2:
        (f0, r0), (f1, r1) = [(r["froude"], r) for r in rows[:2]]
        out["froude_to_zero"] = {k: float(r0[k] - f0 * (r1[k] - r0[k]) / (f1 - f0))
                                 for k in DYNAMIC_KEYS}
    return out


def _comparison(limit, heights, slender, dynamic) -> list[dict[str, Any]]:
    """The rows of REPRODUCTION.md's comparison table."""
    rows = []
    for key, mk, name in (("width_from_feed_lc", paper.MK_WIDTH_LC, "w_f"),
                          ("fold_height_lc", paper.MK_HEIGHT_LC, "h_f")):
        e = limit.get(key) or {}
        v = e.get("value")
        how = (f"Richardson at the measured order {e['order']:.2f}" if e.get("order") is not None
               else "first-order Richardson" if v is not None else "too few spacings")
        rows.append({"quantity": f"{name} / l_c, a0 -> 0 ({how}; vs Mahadevan-Keller)",
                     "paper": mk, "ours": v, "difference": None if v is None else v - mk,
                     "relative_difference": rel(v, mk), "target": "0.3 %",
                     "pass": None if v is None else abs(rel(v, mk)) <= 0.003,
                     "note": "" if not e else f"finest a0 = {e['finest_lc']:g} l_c: "
                             f"{100 * rel(e['finest'], mk):+.2f} %"})
    base = [r for r in heights if r.get("closed") and r["height_lc"] == 9.0]
    for r in heights:
        if not base or not r.get("closed") or r is base[0]:
            continue
        for key, name in (("width_from_feed_lc", "w_f"), ("fold_height_lc", "h_f")):
            d = rel(r[key], base[0][key])
            rows.append({"quantity": f"{name} at H = {r['height_lc']:g} l_c vs H = 9 l_c "
                                     f"(a0 = {r['spacing_lc']:g} l_c)",
                         "paper": None, "ours": r[key], "difference": None,
                         "relative_difference": d, "target": "0.3 %",
                         "pass": abs(d) <= 0.003,
                         "note": "independent of H (paper, Sec. III B)"})
    for key, name, theirs, mk in (
            ("width_from_feed_lc", "w_f", paper.QUASISTATIC_WIDTH_LC, paper.MK_WIDTH_LC),
            ("fold_height_lc", "h_f", paper.QUASISTATIC_HEIGHT_LC, paper.MK_HEIGHT_LC)):
        ext = extensibility(slender, key)
        if ext.get("coefficient") is None:
            continue
        least = min(ext["direct"], key=float)
        fitted = (f"fit c (l_c/h)^-q: q = {ext['exponent']:.2f}, {ext['at_most_slender']:.1e}"
                  if ext["exponent"] is not None else "no exponent measured")
        rows.append({"quantity": f"extensibility's effect on {name} at l_c/h = "
                                 f"{ext['most_slender']:.0f} ({name} / inextensible - 1: "
                                 f"l_c/h = {least}'s x ({least}/{ext['most_slender']:.0f})^2)",
                     "paper": rel(theirs, mk), "ours": ext["scaled_by_strain"],
                     "difference": ext["scaled_by_strain"] - rel(theirs, mk),
                     "relative_difference": None, "target": "", "pass": None,
                     "note": f"paper: {theirs:g} vs MK {mk:g}; l_c/h = {least}: "
                             f"{100 * ext['direct'][least]:+.2f} %; {fitted}"})
    for key, name in (("width_from_feed_lc", "w_f (far end to the feed line)"),
                      ("fold_height_lc", "h_f")):
        dz = (dynamic.get("froude_to_zero") or {}).get(key)
        ours = (limit.get(key) or {}).get("value")
        if dz is None or ours is None:
            continue
        rows.append({"quantity": f"dynamic runs' {name}, Fr -> 0 (linear from the two "
                                 f"smallest Fr)", "paper": None, "ours": dz, "difference": None,
                     "relative_difference": rel(dz, ours), "target": "", "pass": None,
                     "note": f"difference: against this method's a0 -> 0 {ours:.4f}"})
    return rows


def run(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    if ctx.dry:
        return {}
    finest = min(s["spacings_lc"])
    done: dict[tuple, dict[str, Any]] = {}

    def case(spacing: float, height: float, ratio: float | None) -> dict[str, Any]:
        # one path per (a0, H, sheet): the parts share their common cases
        key = (spacing, height, ratio)
        if key not in done:
            done[key] = _case(s, spacing, height, ratio, shapes=spacing == finest and
                              height == s["height_lc"] and ratio is None)
        return done[key]

    spacing = [case(a, s["height_lc"], None) for a in s["spacings_lc"]]
    heights = [case(s["spacing_lc"], h, None) for h in s["heights_lc"]]
    # the paper's sheet (l_c/h = 399) and the less slender ones
    slender = [case(s["spacing_lc"], s["height_lc"], r) for r in [None, *s["slenderness"]]]
    # the continuation step alone: a0 / steps_per_particle at the coarsest spacing
    step = [_case(s, max(s["spacings_lc"]), s["height_lc"], None, steps_per_particle=n)
            for n in s["steps_per_particle"]]
    done.update({("step", r["steps_per_particle"]): r for r in step})
    # the start's symmetry-breaking tilt [rad] (the default 1e-3 is the spacing series')
    tilt = [_case(s, s["spacing_lc"], s["height_lc"], None, perturbation=t)
            for t in s["perturbations"]]
    done.update({("tilt", r["perturbation"]): r for r in tilt})
    closed = [r for r in spacing if r["closed"]]
    limit = {k: extrapolate([r["spacing_lc"] for r in closed], [r[k] for r in closed])
             for k in ("width_from_feed_lc", "fold_height_lc", "fed_at_close_lc",
                       "closing_x_lc")} if len(closed) >= 2 else {}
    dynamic = _dynamic(ctx)
    every = list(done.values())
    return {"spacing": spacing, "heights": heights, "slenderness": slender, "step": step,
            "perturbation": tilt,
            "limit": limit,
            "extensibility": {k: extensibility(slender, k)
                              for k in ("width_from_feed_lc", "fold_height_lc")},
            "dynamic": dynamic,
            "comparison": _comparison(limit, heights, slender, dynamic),
            "uncached_cases": {"method": "quasistatic", "cases": len(every),
                               "spacing_lc": sorted({r["spacing_lc"] for r in every}),
                               "wall_seconds": sum(r["wall_seconds"] for r in every)},
            "paper": {"mk_width_lc": paper.MK_WIDTH_LC, "mk_height_lc": paper.MK_HEIGHT_LC,
                      "fold_width_lc": paper.QUASISTATIC_WIDTH_LC,
                      "fold_height_lc": paper.QUASISTATIC_HEIGHT_LC}}


def plot(doc: dict[str, Any], path) -> None:
    """(a) Fig. 2's curves 1-6 at the finest spacing; (b) w_f and h_f against a0, relative
    to MK's, with the extrapolation; (c) w_f of the dynamic runs against Fr, and this
    method's."""
    from .figures import LINES, PAPER_COLOR, _figure, _save, _shape, _sheet_frame, _stamp

    fig, ax = _figure(12.0, 3.6, ncols=3, gridspec_kw={"width_ratios": [1.6, 1, 1]})
    a, b, c = ax[0]
    runs = [r for r in doc.get("spacing", []) if r.get("closed")]
    shaped = [r for r in runs if r.get("shapes")]
    if shaped:
        r = shaped[0]
        for i, (k, xy) in enumerate(sorted(r["shapes"].items())):
            _shape(a, xy, color="k", lw=1.0 if k != "6" else 1.8, ls=LINES[i % len(LINES)],
                   label=f"{k}: fed {r['curves_fed_lc'][k]:.2f} $l_c$")
        _sheet_frame(a, (-0.3, 4.5))
        a.set_title(f"(a) curves 1-6, $a_0$ = {r['spacing_lc']:g} $l_c$: $w_f$ = "
                    f"{r['width_from_feed_lc']:.4f}, $h_f$ = {r['fold_height_lc']:.4f} $l_c$",
                    fontsize=8)
        a.legend(fontsize=6, loc="upper left")
    if runs:  # both against MK in %, with the 0.3 % band
        x = [q["spacing_lc"] for q in runs]
        lim = doc.get("limit", {})
        for key, mk, m, name in (("width_from_feed_lc", paper.MK_WIDTH_LC, "s", "w_f"),
                                 ("fold_height_lc", paper.MK_HEIGHT_LC, "o", "h_f")):
            b.plot(x, [100 * (q[key] / mk - 1) for q in runs], "k" + m + "-", mfc="none",
                   label=f"${name[0]}_f$")
            v = (lim.get(key) or {}).get("value")
            if v is not None:
                b.plot([0.0], [100 * (v / mk - 1)], "k" + m,
                       label=f"$a_0 \\to 0$: {v:.4f} ({100 * (v / mk - 1):+.2f} %)")
        b.axhspan(-0.3, 0.3, color=PAPER_COLOR, alpha=0.15, lw=0, label="MK $\\pm$ 0.3 %")
        b.axhline(0.0, color=PAPER_COLOR, lw=0.8)
        b.set_xlabel("$a_0 / l_c$")
        b.set_ylabel("curve 6 vs Mahadevan-Keller (%)")
        b.set_xlim(-0.005, 1.1 * max(x))
        b.legend(fontsize=6)
        b.set_title("(b) curve 6's $w_f$, $h_f$ against the spacing", fontsize=8)
    dyn = (doc.get("dynamic") or {}).get("rows") or []
    if dyn:
        fr = [q["froude"] for q in dyn]
        c.plot(fr, [q["width_from_feed_lc"] for q in dyn], "kD-", mfc="none",
               label="dynamic (study quasistatic)")
        v = ((doc.get("limit") or {}).get("width_from_feed_lc") or {}).get("value")
        if v is not None:
            c.plot([0.0], [v], "ks", label="this method, $a_0 \\to 0$")
        c.axhline(paper.MK_WIDTH_LC, color=PAPER_COLOR, lw=0.8, label="MK")
        c.set_xlabel("Fr = $V_0 / \\sqrt{gH}$")
        c.set_ylabel("$w_f / l_c$ (far end to the feed line)")
        c.set_xlim(-0.002, 1.1 * max(fr))
        c.legend(fontsize=6)
        c.set_title("(c) the dynamic runs as $V_0 \\to 0$", fontsize=8)
    _stamp(fig, doc)
    _save(fig, path)


STUDY = Study(
    "quasistatic-limit", "Quasistatic limit by equilibrium continuation: w_f, h_f vs a0, "
    "H, l_c/h", "Figs. 2-3 (Sec. III B)",
    defaults={"spacings_lc": [0.1, 0.05, 0.025, 0.0125], "height_lc": 9.0,
              "spacing_lc": 0.05, "heights_lc": [6.0, 9.0, 12.0, 18.0],
              "slenderness": [20.0, 10.0, 5.0], "settle_lc": 2.0, "max_fed_lc": 16.0,
              "steps_per_particle": [8, 16], "perturbations": [1e-4, 1e-2]},
    quick={"spacings_lc": [0.1, 0.05], "spacing_lc": 0.1, "heights_lc": [6.0, 9.0],
           "slenderness": [10.0], "steps_per_particle": [], "perturbations": []},
    run=run, plot=plot)
