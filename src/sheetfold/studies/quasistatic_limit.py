"""Study ``quasistatic-limit``: the first fold by the equilibrium-continuation method
(``numerics.method = "quasistatic"``, :mod:`sheetfold.statics`): w_f, h_f against a0, H and
the sheet's slenderness l_c / h (extensibility), against Mahadevan & Keller's, and Fig. 2's
curves 1-6 (docs/quasistatic.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import paper
from .common import rel, round_shape
from .study import Context, Study

#: the paper's sheet (Table I, docs/paper-notes.md) without viscosity, fed slowly
BASE = {"sheet": {"youngs_modulus": 300e6, "thickness": 100e-6, "density": 400.0,
                  "viscosity": 0.0, "width": 1.0},
        "feed": {"height_lc": 9.0, "froude": 0.01},
        "numerics": {"method": "quasistatic", "spacing_lc": 0.1},
        "run": {"fed_length_lc": 9.0, "frames": 100}}
#: the first fold's widths and height reported per case (curve 6)
KEYS = ("width_from_feed_lc", "span_lc", "fold_width_lc", "loop_width_lc", "fold_height_lc")


def youngs_for_slenderness(ratio: float, s: dict[str, Any]) -> float:
    """E giving l_c / h = ``ratio`` for the base sheet: l_c^3 = E h^2 / (12 rho g)."""
    h, rho = BASE["sheet"]["thickness"], BASE["sheet"]["density"]
    return 12.0 * rho * 9.81 * h * ratio**3


def _case(s: dict[str, Any], spacing: float, height: float, ratio: float | None
          ) -> dict[str, Any]:
    """One path to ``settle_lc`` l_c past the first fold's closing."""
    import time

    from .. import config
    from ..statics.run import follow_problem

    d = {k: dict(v) for k, v in BASE.items()}
    d["numerics"]["spacing_lc"] = spacing
    d["feed"]["height_lc"] = height
    d["run"]["fed_length_lc"] = s["max_fed_lc"]
    if ratio is not None:
        d["sheet"]["youngs_modulus"] = youngs_for_slenderness(ratio, s)
    problem = config.from_dict(d)
    start = time.monotonic()
    path, frames, fold = follow_problem(problem, settle_lc=s["settle_lc"])
    l_c = problem.derived.gravitobending_length
    row: dict[str, Any] = {"spacing_lc": spacing, "height_lc": height,
                           "slenderness": l_c / problem.sheet.thickness,
                           "wall_seconds": time.monotonic() - start,
                           "closed": fold["closed"], "snaps": len(path.jumps),
                           "max_residual_weights": path.residual}
    if fold["closed"]:
        row.update({k: fold["curve6"][k] for k in KEYS})
        row["fold_height_close_lc"] = fold["curve5"]["fold_height_lc"]
        row["fed_at_close_lc"] = fold["fed_at_close_lc"]
        row["closing_x_lc"] = fold["footprints_lc"][1]
        row["shapes"] = {c: {"fed_length_lc": v["fed_length_lc"],
                             "xy": round_shape(frames.pos[v["frame"]], l_c)}
                         for c, v in fold["curves"].items()}
    return row


def extrapolate(a0: list[float], values: list[float]) -> dict[str, Any]:
    """Richardson from the two finest spacings, first and second order, and the observed
    order from three (None where the differences do not shrink)."""
    x = np.array(a0, float)
    v = np.array(values, float)
    order = np.argsort(x)
    x, v = x[order], v[order]
    out: dict[str, Any] = {"first_order": float(2 * v[0] - v[1]) if x[1] == 2 * x[0] else None,
                           "second_order": float((4 * v[0] - v[1]) / 3)
                           if x[1] == 2 * x[0] else None, "observed_order": None}
    if len(v) >= 3 and (v[1] - v[0]) * (v[2] - v[1]) > 0:
        out["observed_order"] = float(np.log2((v[2] - v[1]) / (v[1] - v[0])))
    return out


def run(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    if ctx.dry:
        return {}
    spacing = [_case(s, a, s["height_lc"], None) for a in s["spacings_lc"]]
    heights = [_case(s, s["spacing_lc"], h, None) for h in s["heights_lc"]]
    slender = [_case(s, s["spacing_lc"], s["height_lc"], r) for r in s["slenderness"]]
    closed = [r for r in spacing if r["closed"]]
    limit = {k: extrapolate([r["spacing_lc"] for r in closed], [r[k] for r in closed])
             for k in ("width_from_feed_lc", "fold_height_lc")} if len(closed) >= 2 else {}
    comparison = []
    for r in closed:
        comparison.append({
            "spacing_lc": r["spacing_lc"],
            "width_error": rel(r["width_from_feed_lc"], paper.MK_WIDTH_LC),
            "height_error": rel(r["fold_height_lc"], paper.MK_HEIGHT_LC)})
    return {"spacing": spacing, "heights": heights, "slenderness": slender,
            "limit": limit, "comparison": comparison,
            "paper": {"mk_width_lc": paper.MK_WIDTH_LC, "mk_height_lc": paper.MK_HEIGHT_LC,
                      "fold_width_lc": paper.QUASISTATIC_WIDTH_LC,
                      "fold_height_lc": paper.QUASISTATIC_HEIGHT_LC}}


def plot(doc: dict[str, Any], path) -> None:
    """(a) Fig. 2's curves 1-6 on the finest spacing; (b) w_f, h_f against a0."""
    from .figures import _figure, _shape, _sheet_frame, LINES, _save

    fig, ax = _figure(10.0, 3.8, ncols=2, gridspec_kw={"width_ratios": [1.5, 1]})
    a, b = ax[0]
    runs = [r for r in doc.get("spacing", []) if r.get("shapes")]
    if runs:
        r = min(runs, key=lambda r: r["spacing_lc"])
        for i, (c, v) in enumerate(sorted(r["shapes"].items())):
            _shape(a, v["xy"], color="k", lw=1.0 if c != "6" else 1.8,
                   ls=LINES[i % len(LINES)], label=f"{c}: fed {v['fed_length_lc']:.2f} $l_c$")
        _sheet_frame(a, (-0.3, 4.5))
        a.set_title(f"(a) quasistatic path, $a_0$ = {r['spacing_lc']:g} $l_c$: curve 6 "
                    f"$w_f$ = {r['width_from_feed_lc']:.4f}, $h_f$ = "
                    f"{r['fold_height_lc']:.4f} $l_c$", fontsize=8)
        a.legend(fontsize=6, loc="upper left")
        x = [q["spacing_lc"] for q in runs]
        b.plot(x, [q["width_from_feed_lc"] for q in runs], "ks-", mfc="none", label="$w_f$")
        b.plot(x, [3.0 * q["fold_height_lc"] for q in runs], "ko-", mfc="none",
               label="3 $h_f$")
        b.axhline(paper.MK_WIDTH_LC, color="r", lw=0.8, label="MK $w_f$")
        b.axhline(3.0 * paper.MK_HEIGHT_LC, color="r", ls="--", lw=0.8, label="3 x MK $h_f$")
        b.set_xlabel("$a_0 / l_c$")
        b.set_xlim(0, 1.1 * max(x))
        b.legend(fontsize=6)
        b.set_title("(b) curve 6 against the spacing", fontsize=8)
    _save(fig, path)


STUDY = Study(
    "quasistatic-limit", "Quasistatic limit by equilibrium continuation: w_f, h_f vs a0, "
    "H, l_c/h", "Figs. 2-3 (Sec. III B)",
    defaults={"spacings_lc": [0.1, 0.05, 0.025], "height_lc": 9.0, "spacing_lc": 0.05,
              "heights_lc": [6.0, 9.0, 12.0], "slenderness": [399.0, 40.0, 10.0, 5.0],
              "settle_lc": 2.0, "max_fed_lc": 16.0},
    quick={"spacings_lc": [0.1, 0.05], "spacing_lc": 0.1, "heights_lc": [6.0, 9.0],
           "slenderness": [10.0]},
    run=run, plot=plot)
