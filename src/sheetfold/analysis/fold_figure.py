"""The figure of docs/fold_analysis.md: the definitions drawn on folds of real runs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .geometry import fold_geometry
from .runs import analyse_run
from .thresholds import CONTACT_HEIGHT_LC, LINE_CONTACT_LC


def _pick_fold(folds: list[dict[str, Any]], steady: dict[str, Any], fold: int | None,
               morphology: str | None = None) -> dict[str, Any]:
    complete = [f for f in folds if f["complete"] and f["index"] >= 1] or folds
    if not complete:
        raise ValueError("the run has no fold to show")
    if fold is not None:
        return next(f for f in folds if f["index"] == fold)
    if morphology is not None:
        pick = [f for f in complete if f["morphology"] == morphology]
        complete = pick or complete
    if steady.get("steady_from_fold") is not None:
        later = [f for f in complete if f["index"] >= steady["steady_from_fold"]]
        if later:
            return later[0]
    return complete[-1]


def _fold_frames(traj, f: dict[str, Any], extra: float = 0.0):
    """(frame indices, positions) of a fold's window, extended by ``extra`` s at the end."""
    t0, t1 = f["measured_from"], f["measured_to"] + extra
    ks = np.flatnonzero((traj.time >= t0 - 1e-12) & (traj.time <= t1 + 1e-12))
    return ks, [p for _, p in traj.frames(list(ks))]


def _draw_fold(ax, tax, run_dir, fold: int | None, label: str, morphology: str | None,
               color: str):
    """A real fold at its closing frame with w_f, h_f, footprints, contact; its h_f(t), w_f(t)."""
    from matplotlib.patches import FancyArrowPatch

    from ..io import Trajectory

    traj = Trajectory(run_dir)
    l_c = float(traj.attrs["gravitobending_length"])
    folds, steady = analyse_run(run_dir)
    f = _pick_fold(folds, steady, fold, morphology)
    first, last = f["first_particle"], f["last_particle"]
    window = f["measured_to"] - f["measured_from"]
    ks, frames = _fold_frames(traj, f, extra=window)
    geo = [fold_geometry(p, first, last, float(traj.attrs["spacing"]), l_c,
                         footprints=f["footprints"]) for p in frames]
    t_rel = (traj.time[ks] - f["measured_from"]) / max(window, 1e-300)
    h = np.array([g["fold_height_lc"] for g in geo])
    w = np.array([g["fold_width_lc"] for g in geo])
    inside = t_rel <= 1.0 + 1e-9
    i_lo, i_hi = int(np.argmin(np.where(inside, h, np.inf))), int(np.argmax(np.where(inside, h, -np.inf)))
    pos = frames[0] / l_c
    seg = pos[first:last + 1]
    ax.plot(pos[:, 0], pos[:, 1], color="0.8", lw=1, zorder=1, label="rest of the sheet")
    for i, ls, name in ((i_lo, ":", "lowest"), (i_hi, "--", "highest")):
        p = frames[i][first:last + 1] / l_c
        ax.plot(p[:, 0], p[:, 1], ls, color=color, lw=0.9, zorder=2,
                label=f"the fold at its {name} in the window")
    ax.plot(seg[:, 0], seg[:, 1], "-", color=color, lw=2.2, zorder=3,
            label=f"fold {f['index']} at its closing frame")
    on = seg[:, 1] < CONTACT_HEIGHT_LC
    both = np.flatnonzero(on[1:] & on[:-1])
    if len(both):
        runs = np.split(both, np.flatnonzero(np.diff(both) > 1) + 1)
        best = max(runs, key=len)
        ax.plot(seg[best[0]:best[-1] + 2, 0], seg[best[0]:best[-1] + 2, 1], color="k", lw=4.5,
                solid_capstyle="butt", zorder=4,
                label=f"contact: longest run with y < {CONTACT_HEIGHT_LC:g} $l_c$")
    x0, x1 = np.array(f["footprints"]) / l_c
    xc = 0.5 * (x0 + x1)
    ax.plot([x0, x1], [0, 0], "v", color="C3", ms=9, zorder=5,
            label="footprints: where the fold began, closed")
    ax.axvline(0.0, color="k", ls="--", lw=0.8)
    ax.axvline(xc, color="C3", ls=":", lw=1.2)
    far = np.array(f["far_end_close"]) / l_c
    top = np.array(f["top_close"]) / l_c
    hc = f["fold_height_close_lc"]
    y_arrow = -0.3
    ax.add_patch(FancyArrowPatch((xc, y_arrow), (far[0], y_arrow), arrowstyle="<->",
                                 mutation_scale=12, color="C3", zorder=6))
    ax.plot([far[0], far[0]], [y_arrow, far[1]], color="C3", lw=0.6)
    ax.text(0.5 * (xc + far[0]), y_arrow - 0.06, f"$w_f$ = {f['fold_width_close_lc']:.2f} $l_c$",
            ha="center", va="top", color="C3", fontsize=8)
    ax.add_patch(FancyArrowPatch((top[0], 0), (top[0], hc), arrowstyle="<->", mutation_scale=12,
                                 color="C2", zorder=6))
    ax.text(top[0] + 0.05, hc + 0.05, f"$h_f$ = {hc:.2f} $l_c$", ha="left", va="bottom",
            color="C2", fontsize=8)
    ax.text(0.03, -0.78, "feed line", ha="left", fontsize=7)
    ax.text(xc + 0.03, -0.93, "centre line", ha="left", fontsize=7, color="C3")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_title(f"{label}: fold {f['index']} ({f['side_name']}), particles {first}-{last}, "
                 f"$l_f$ = {f['fold_length_lc']:.2f} $l_c$, contact "
                 f"{f['contact_length_close_lc']:.2f} $l_c$: {f['morphology']} contact; "
                 f"window means $w_f$ = {f['fold_width_lc']:.2f}, $h_f$ = {f['fold_height_lc']:.2f}",
                 fontsize=8.5)
    span = max(abs(seg[:, 0]).max(), 1.0)
    ax.set_xlim(-span - 0.5, span + 0.5)
    ax.set_ylim(-1.0, max(hc + 0.5, 1.4))
    ax.set_aspect("equal")
    ax.set_xlabel("x / $l_c$")
    ax.set_ylabel("y / $l_c$")
    ax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    tax.plot(t_rel, h / f["fold_height_lc"], "-", color=color,
             label=f"{label.split(':')[0]} $h_f(t)$ / window mean")
    tax.plot(t_rel, w / f["fold_width_lc"], "--", color=color,
             label=f"{label.split(':')[0]} $w_f(t)$ / window mean")
    return f


def _contact_panel(ax, runs: Sequence[Path | str]) -> None:
    """Contact length vs l_f of the complete folds (index >= 1) of several runs."""
    from ..io import Trajectory

    for n, run in enumerate(runs):
        traj = Trajectory(run)
        cfg = traj.config
        try:
            fr = cfg["feed"]["speed"] / math.sqrt(cfg["sheet"]["gravity"] * cfg["feed"]["height"])
            name = f"{Path(run).name}: $V_0/\\sqrt{{gH}}$ = {fr:.2g}"
        except (KeyError, TypeError, ZeroDivisionError):
            name = Path(run).name
        folds, _ = analyse_run(run)
        fs = [f for f in folds if f["complete"] and f["index"] >= 1]
        if not fs:
            continue
        lf = np.array([f["fold_length_lc"] for f in fs])
        c = np.array([f["contact_length_lc"] for f in fs])
        lo = c - np.array([f["contact_length_min_lc"] for f in fs])
        hi = np.array([f["contact_length_max_lc"] for f in fs]) - c
        ax.errorbar(lf, c, yerr=[lo, hi], fmt="os^Dv"[n % 5], ms=5, capsize=2, lw=0.8,
                    label=name)
    ax.axhline(LINE_CONTACT_LC, color="k", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0] if ax.get_xlim()[0] > 0 else 0.2, LINE_CONTACT_LC + 0.05,
            f"threshold {LINE_CONTACT_LC:g} $l_c$: above, line contact", fontsize=7)
    ax.axvline(4.65, color="0.5", ls=":", lw=1)
    ax.text(4.7, ax.get_ylim()[1] * 0.9, "paper $l_{f,c}$ = 4.65 $l_c$", fontsize=7, color="0.4")
    ax.set_xlabel("$l_f$ / $l_c$")
    ax.set_ylabel("contact length / $l_c$")
    ax.set_title("(d) sheet on the ground within each fold (window mean, bars: min-max) for "
                 "every complete fold after the first", fontsize=8.5)
    ax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


def plot_fold_definitions(run_dir: Path | str, out_png: Path | str, *, fold: int | None = None,
                          point_run: Path | str | None = None, point_fold: int | None = None,
                          contact_runs: Sequence[Path | str] = ()) -> Path:
    """The figure of docs/fold_analysis.md: the definitions drawn on folds of real runs.

    ``run_dir`` gives a line-contact fold (default: the first steady fold, else the last
    complete one), ``point_run`` optionally a point-contact fold; then a panel of how their
    h_f and w_f vary over the window they are averaged on, and, with ``contact_runs``, the
    contact length against l_f of every fold of those runs (the morphology threshold).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(run_dir, fold, "line", "C0")]
    if point_run:
        panels.append((point_run, point_fold, "point", "C1"))
    rows = [3.6] * len(panels) + [2.2] + ([2.6] if contact_runs else [])
    fig = plt.figure(figsize=(11, sum(rows) + 0.4))
    gs = fig.add_gridspec(len(rows), 1, height_ratios=rows)
    tax = fig.add_subplot(gs[len(panels)])
    for row, (run, n, morph, color) in enumerate(panels):
        ax = fig.add_subplot(gs[row])
        _draw_fold(ax, tax, run, n, f"({'ab'[row]}) {Path(run).name}", morph, color)
    tax.axvspan(0.0, 1.0, color="0.92", zorder=0)
    tax.axhline(1.0, color="k", lw=0.6)
    tax.set_xlabel("(t - closing time) / window length   (window shaded: closing frame to the "
                   "next fold's closing frame)")
    tax.set_ylabel("value / window mean")
    tax.set_title(f"({'abc'[len(panels)]}) the folds keep vibrating after they close: "
                  "w_f and h_f are averaged over the window", fontsize=8.5)
    tax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if contact_runs:
        _contact_panel(fig.add_subplot(gs[-1]), contact_runs)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
