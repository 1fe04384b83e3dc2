"""Figures and animations of a run: ``sheetfold plot DIR`` and ``sheetfold animate DIR``.

Everything here reads only ``DIR/trajectory.h5`` (see :mod:`sheetfold.io`); nothing reruns
the simulation.  Lengths are drawn nondimensional, in units of the gravito-bending length
``l_c = (EI / rho h w g)^(1/3)``, with the ground at y = 0 and the feed point at (0, H/l_c),
as in Figs. 2, 4 and 5 of Pan, Phani & Green, Phys. Rev. E 101, 013002 (2020).

* :func:`plot_snapshots`: sheet snapshots coloured by time, with a colorbar in t and in
  fed length / l_c, the ground and the feed point (Figs. 2 and 4).
* :func:`plot_final`: the last configuration with the touchdown points (Fig. 5).
* :func:`plot_energy`: the energy budget against time: changes of the stored terms, the
  energy put in, the cumulative dissipation and the budget residual.
* :func:`plot_run`: the three panels above in one figure, ``DIR/snapshots.png``.
* :func:`animate_run`: the folding as ``DIR/folding.mp4`` (imageio + imageio-ffmpeg) or a
  GIF (Pillow), with fixed axis limits and a time / fed-length label on every frame.

Figures written to files are drawn on Agg canvases (no display needed, no pyplot state);
``plot_snapshots`` / ``plot_energy`` / ``plot_final`` draw on any given axes, or on a new
pyplot figure when ``ax`` is None.  Outputs are written to a temporary file in the same folder
and renamed into place, so an interrupted command never leaves a half-written file.
matplotlib is imported lazily: importing this module (which the CLI always does) is cheap.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import numpy as np

from .io import TRAJECTORY, Trajectory, open_for_reading
from .params import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: default output names inside the run folder
SNAPSHOTS_PNG = "snapshots.png"
ANIMATION = "folding"  # + ".mp4" / ".gif"
FORMATS = ("mp4", "gif")

#: a compact, paper-like style used for the figures this module writes itself
STYLE: dict[str, Any] = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif", "Times New Roman", "Times"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 8.5,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "xtick.minor.visible": True,
    "ytick.minor.visible": True,
    "axes.linewidth": 0.8,
    "lines.linewidth": 1.2,
    "savefig.dpi": 200,
}

#: sheet colour where a single colour is wanted
SHEET_COLOR = "#1f3a93"


# --------------------------------------------------------------------------------------
# run folder, scales and derived quantities
# --------------------------------------------------------------------------------------

def open_run(run_dir: Path | str) -> tuple[Path, Trajectory]:
    """The run folder and its trajectory; a ParameterError("DIR", ...) if there is none.

    ``run_dir`` may also be the ``trajectory.h5`` file itself.
    """
    path = Path(run_dir)
    if path.is_file() and path.suffix in (".h5", ".hdf5"):
        path, file = path.parent, path
    else:
        file = path / TRAJECTORY
    if not path.is_dir() or not file.is_file():
        raise ParameterError("DIR", str(run_dir), "a run folder containing trajectory.h5")
    try:
        traj = Trajectory(file)
    except (OSError, KeyError) as e:
        raise ParameterError("DIR", str(run_dir), "a run folder containing trajectory.h5",
                             f"{file} is not a readable trajectory: {e}") from None
    if len(traj) == 0:
        raise ParameterError("DIR", str(run_dir), "a run folder containing trajectory.h5",
                             "the trajectory has no frames yet")
    return path, traj


def length_scale(traj: Trajectory) -> float:
    """l_c [m], the unit of the plotted lengths (1 if the file does not record it)."""
    lc = float(traj.attrs.get("gravitobending_length", math.nan))
    return lc if math.isfinite(lc) and lc > 0 else 1.0


def feed_height(traj: Trajectory) -> float:
    """H [m]: from the run's configuration, else the top of the first frame."""
    h = traj.config.get("feed", {}).get("height")
    if h is not None:
        return float(h)
    return float(np.max(traj.positions(0)[:, 1]))


def fed_length(traj: Trajectory, time: np.ndarray | None = None) -> np.ndarray:
    """Sheet length fed through the feed point by ``time`` (default: each frame's time) [m].

    V0 t, less what the start-up ramp (``options.start = "ramp"``, a sin^2 rise of the feed
    speed over ``ramp_length_lc``) did not feed.  NaN if the file records no feed speed.
    """
    t = np.asarray(traj.time if time is None else time, dtype=float)
    v0 = traj.config.get("feed", {}).get("speed")
    if v0 is None:
        return np.full_like(t, np.nan)
    v0 = float(v0)
    ramp = _ramp_time(traj, v0)
    if ramp <= 0:
        return v0 * t
    tr = np.clip(t, 0.0, ramp)
    during = v0 * (tr / 2 - ramp * np.sin(np.pi * tr / ramp) / (2 * np.pi))
    return during + v0 * np.maximum(t - ramp, 0.0)


def _ramp_time(traj: Trajectory, v0: float) -> float:
    try:  # the feeding module's own rule, from the saved problem
        from .config import from_saved
        from .feeding import feed_speed_ramp_time

        return float(feed_speed_ramp_time(from_saved(traj.config)))
    except (KeyError, TypeError, ValueError):  # a partial configuration (e.g. a hand-made file)
        opts = traj.config.get("numerics", {}).get("options", {})
        if opts.get("start") != "ramp" or not opts.get("ramp_length_lc"):
            return 0.0
        return 2.0 * float(opts["ramp_length_lc"]) * length_scale(traj) / v0


def describe(traj: Trajectory) -> str:
    """A one-line parameter label: H/l_c, V0/sqrt(gH), mu/mu_*, a0/l_c (what is known)."""
    c, lc = traj.config, length_scale(traj)
    parts = []
    h = c.get("feed", {}).get("height")
    v0 = c.get("feed", {}).get("speed")
    sheet = c.get("sheet", {})
    g = sheet.get("gravity", 9.81)
    if h is not None:
        parts.append(rf"$H = {h / lc:.3g}\,l_c$")
        if v0 is not None:
            parts.append(rf"$V_0/\sqrt{{gH}} = {v0 / math.sqrt(g * h):.3g}$")
        if "viscosity" in sheet and "density" in sheet:
            mu_star = sheet["density"] * math.sqrt(g * h ** 3)
            parts.append(rf"$\mu/\mu_* = {sheet['viscosity'] / mu_star:.3g}$")
    a0 = c.get("numerics", {}).get("spacing", traj.attrs.get("spacing"))
    if a0 is not None:
        parts.append(rf"$a_0 = {float(a0) / lc:.3g}\,l_c$")
    parts.append(rf"$l_c = {lc * 1e3:.3g}$ mm")
    return ",  ".join(parts)


def frames_at(traj: Trajectory, times: Sequence[float]) -> list[int]:
    """Indices of the frames nearest to the given times [s]."""
    t = np.asarray(traj.time)
    return [int(np.abs(t - ti).argmin()) for ti in times]


def frames_evenly(traj: Trajectory, n: int, t_range: tuple[float, float] | None = None) -> list[int]:
    """``n`` frames evenly spaced in time over ``t_range`` (default: the whole run)."""
    t = np.asarray(traj.time)
    t0, t1 = (t[0], t[-1]) if t_range is None else t_range
    return sorted(set(frames_at(traj, np.linspace(t0, t1, max(1, n)))))


def extent(traj: Trajectory, frames: Sequence[int] | None = None, block: int = 64
           ) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) [m] over the given frames (default: all frames in the file)."""
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    with open_for_reading(traj.path) as f:
        ds = f["positions"]
        if frames is None:
            for k in range(0, len(traj), block):
                chunk = ds[k: k + block, : max(1, int(np.max(traj.n[k: k + block])))]
                lo = np.fmin(lo, np.nanmin(chunk, axis=(0, 1)))
                hi = np.fmax(hi, np.nanmax(chunk, axis=(0, 1)))
        else:
            for k in frames:
                p = ds[k, : traj.n[k]]
                if len(p):
                    lo, hi = np.fmin(lo, p.min(axis=0)), np.fmax(hi, p.max(axis=0))
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def _limits(traj: Trajectory, box: tuple[float, float, float, float]
            ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Nondimensional axis limits holding ``box`` [m], the ground and the feed point."""
    lc, h = length_scale(traj), feed_height(traj)
    xmin, xmax = min(box[0], 0.0) / lc, max(box[1], 0.0) / lc
    ytop = max(box[3], h) / lc
    pad = 0.06 * max(ytop, xmax - xmin, 1.0)
    xmin, xmax = xmin - pad, xmax + pad
    if xmax - xmin < 0.5 * ytop:  # keep a hanging, unfolded sheet from a sliver-thin panel
        mid, half = 0.5 * (xmin + xmax), 0.25 * ytop
        xmin, xmax = mid - half, mid + half
    return (xmin, xmax), (min(box[2] / lc, 0.0) - pad, ytop + pad)


# --------------------------------------------------------------------------------------
# drawing on axes
# --------------------------------------------------------------------------------------

def _new_axes(ax: "Axes | None", figsize: tuple[float, float]) -> "Axes":
    """``ax``, or the axes of a new pyplot figure in the module's STYLE."""
    if ax is not None:
        return ax
    import matplotlib as mpl
    import matplotlib.pyplot as plt

    with mpl.rc_context(STYLE):
        _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


@contextmanager
def _styled(ax: "Axes | None") -> Iterator[None]:
    """STYLE while drawing on a figure this module creates; the caller's rc otherwise."""
    if ax is not None:
        yield
        return
    import matplotlib as mpl

    with mpl.rc_context(STYLE):
        yield


def draw_scene(ax: "Axes", traj: Trajectory, *, ground: bool = True, feed: bool = True,
               feed_label: bool = True) -> None:
    """The ground (y = 0, hatched below) and the feed point (0, H/l_c) on nondimensional axes."""
    import matplotlib.transforms as mtransforms

    if ground:
        trans = mtransforms.blended_transform_factory(ax.transAxes, ax.transData)
        ax.axhline(0.0, color="k", lw=0.9, zorder=1.5, gid="sheetfold-ground")
        ax.fill_between([0.0, 1.0], -1e3, 0.0, transform=trans, facecolor="none",
                        edgecolor="0.55", hatch="////", lw=0.0, zorder=0.5)
    if feed:
        yh = feed_height(traj) / length_scale(traj)
        ax.plot([0.0], [yh], marker="v", ms=6, color="k", ls="none", zorder=5, clip_on=False,
                gid="sheetfold-feed", label="_feed point")
        if feed_label:
            ax.annotate("feed", (0.0, yh), xytext=(6, -2), textcoords="offset points",
                        ha="left", va="center", fontsize="small")


def _label_axes(ax: "Axes") -> None:
    ax.set_xlabel(r"$x/l_c$")
    ax.set_ylabel(r"$y/l_c$")
    ax.set_aspect("equal", adjustable="box")


def plot_snapshots(traj: Trajectory, ax: "Axes | None" = None,
                   times: Sequence[float] | None = None, n: int = 8, *,
                   frames: Sequence[int] | None = None,
                   t_range: tuple[float, float] | None = None,
                   cmap: str = "viridis", colorbar: bool = True, numbers: bool = False,
                   ground: bool = True, feed: bool = True, limits: bool = True,
                   cax: "Axes | None" = None, lw: float = 1.1) -> "Axes":
    """Sheet snapshots on nondimensional axes (x/l_c, y/l_c), coloured by time.

    The frames drawn are those nearest to ``times`` [s], or the given ``frames``, or ``n``
    frames evenly spaced over ``t_range`` (default: the whole run).  Each snapshot is a line
    with ``gid = "sheetfold-frame-<k>"`` (k the frame index) holding positions / l_c; with
    ``numbers`` the curves are numbered 1, 2, ... (as in the paper) at their point farthest
    from the feed line x = 0.
    The colorbar (in ``cax`` if given) shows t [s] and the fed length / l_c.  Returns the axes.
    """
    with _styled(ax):
        return _plot_snapshots(**locals())


def _plot_snapshots(traj: Trajectory, ax: "Axes | None" = None,
                   times: Sequence[float] | None = None, n: int = 8, *,
                   frames: Sequence[int] | None = None,
                   t_range: tuple[float, float] | None = None,
                   cmap: str = "viridis", colorbar: bool = True, numbers: bool = False,
                   ground: bool = True, feed: bool = True, limits: bool = True,
                   cax: "Axes | None" = None, lw: float = 1.1) -> "Axes":
    import matplotlib as mpl

    ax = _new_axes(ax, (4.4, 4.2))
    if frames is None:
        frames = frames_at(traj, times) if times is not None else frames_evenly(traj, n, t_range)
    frames = list(dict.fromkeys(int(k) % len(traj) for k in frames))  # unique, in order
    lc = length_scale(traj)
    t = np.asarray(traj.time)
    tk = t[frames]
    lo, hi = (float(tk.min()), float(tk.max())) if len(tk) > 1 else (float(t[0]), float(t[-1]))
    if hi <= lo:
        hi = lo + 1.0
    norm = mpl.colors.Normalize(lo, hi)
    cm = mpl.colormaps[cmap]
    # the colormap's light end vanishes on white paper: use 0 .. 0.9 of it
    color = lambda time: cm(0.9 * norm(time))  # noqa: E731
    for j, (k, (time, pos)) in enumerate(zip(frames, traj.frames(frames))):
        xy = pos / lc
        ax.plot(xy[:, 0], xy[:, 1], color=color(time), lw=lw, zorder=2 + j / 100,
                gid=f"sheetfold-frame-{k}", label=f"t = {time:.4g} s")
        if numbers and len(xy) and len(frames) > 1:
            i = int(np.abs(xy[:, 0]).argmax())
            side = 1.0 if xy[i, 0] >= 0 else -1.0
            ax.annotate(str(j + 1), xy[i], xytext=(4 * side, 0), textcoords="offset points",
                        ha="left" if side > 0 else "right", va="center", fontsize=6.5,
                        color=color(time))
    draw_scene(ax, traj, ground=ground, feed=feed)
    if limits:
        (x0, x1), (y0, y1) = _limits(traj, extent(traj, frames))
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    _label_axes(ax)
    if colorbar:
        sm = mpl.cm.ScalarMappable(norm=mpl.colors.Normalize(lo, hi),
                                   cmap=mpl.colors.ListedColormap(cm(np.linspace(0, 0.9, 256))))
        if cax is not None:
            cb = ax.figure.colorbar(sm, cax=cax)
        else:
            cb = ax.figure.colorbar(sm, ax=ax, fraction=0.05, pad=0.02, aspect=35, shrink=0.9)
        cb.set_label(r"$t$ (s)")
        _fed_axis(cb.ax, traj, "left", r"fed length / $l_c$")
    return ax


def _fed_axis(ax: "Axes", traj: Trajectory, where: str, label: str):
    """A secondary axis on ``ax`` (time axis) in fed length / l_c; None if unknown."""
    from matplotlib.ticker import FixedLocator, MaxNLocator

    lc = length_scale(traj)
    grid = np.linspace(0.0, max(float(traj.time[-1]), 1e-12) * 1.5 + 1e-12, 2001)
    fed = fed_length(traj, grid) / lc
    if not np.all(np.isfinite(fed)) or fed[-1] <= 0:
        return None
    fwd = lambda t: np.interp(t, grid, fed)  # noqa: E731
    inv = lambda f: np.interp(f, fed, grid)  # noqa: E731
    horizontal = where in ("top", "bottom")
    t0, t1 = ax.get_xlim() if horizontal else ax.get_ylim()
    # round fed lengths, thinned where the start-up ramp crowds them together in t
    ticks, last = [], -np.inf
    for f in MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]).tick_values(fwd(t0), fwd(t1)):
        tf = float(inv(f))
        if t0 - 1e-12 <= tf <= t1 + 1e-12 and tf - last >= 0.12 * (t1 - t0):
            ticks.append(f)
            last = tf
    if horizontal:
        sec = ax.secondary_xaxis(where, functions=(fwd, inv))
        sec.set_xlabel(label)
        sec.xaxis.set_major_locator(FixedLocator(ticks))
    else:
        sec = ax.secondary_yaxis(where, functions=(fwd, inv))
        sec.set_ylabel(label)
        sec.yaxis.set_major_locator(FixedLocator(ticks))
    sec.minorticks_off()
    sec.tick_params(which="both", direction="in")
    return sec


def plot_final(traj: Trajectory, ax: "Axes | None" = None, *, frame: int = -1,
               touchdowns: bool = True, limits: bool = True, info: bool = True) -> "Axes":
    """One configuration (default the last frame) with the touchdown points, like Fig. 5.

    ``info`` writes the time and fed length in the corner.
    """
    with _styled(ax):
        return _plot_final(**locals())


def _plot_final(traj: Trajectory, ax: "Axes | None" = None, *, frame: int = -1,
               touchdowns: bool = True, limits: bool = True, info: bool = True) -> "Axes":
    ax = _new_axes(ax, (3.4, 4.6))
    k = int(frame) % len(traj)
    lc = length_scale(traj)
    pos = traj.positions(k) / lc
    ax.plot(pos[:, 0], pos[:, 1], color=SHEET_COLOR, lw=1.1, zorder=3,
            gid=f"sheetfold-frame-{k}", label="sheet")
    if touchdowns and len(traj.touchdown_index):
        sel = (traj.touchdown_time <= traj.time[k] + 1e-12) & (traj.touchdown_index < len(pos))
        idx = traj.touchdown_index[sel]
        if len(idx):
            ax.plot(pos[idx, 0], pos[idx, 1], ls="none", marker="o", ms=3.5, mfc="white",
                    mec="#c0392b", mew=1.0, zorder=4, label="touchdowns")
    draw_scene(ax, traj)
    if limits:
        (x0, x1), (y0, y1) = _limits(traj, extent(traj, [k]))
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    _label_axes(ax)
    if info:
        fed = fed_length(traj, np.array([traj.time[k]]))[0] / lc
        text = rf"$t = {traj.time[k]:.3g}$ s"
        if math.isfinite(fed):
            text += "\n" + rf"fed ${fed:.3g}\,l_c$"
        ax.text(0.04, 0.97, text, transform=ax.transAxes, ha="left", va="top", fontsize="small")
    handles = [h for h in ax.get_lines() if h.get_label() == "touchdowns"]
    if handles:
        ax.legend(handles=handles, loc="center right", handlelength=1.0, borderaxespad=0.3)
    return ax


#: energy curves: (label, keys summed, style); the stored terms are drawn as changes from t = 0
_STORED = [
    (r"$\Delta E_\mathrm{kin}$", ("kinetic",), dict(color="#e67e22")),
    (r"$\Delta E_\mathrm{grav}$", ("gravitational",), dict(color="#27ae60")),
    (r"$\Delta E_\mathrm{axial}$", ("axial",), dict(color="#8e44ad")),
    (r"$\Delta E_\mathrm{bend}$", ("bending",), dict(color="#2980b9")),
    (r"$\Delta E_\mathrm{contact}$", ("contact",), dict(color="#7f8c8d")),
]


def _energy_unit(scale: float) -> tuple[float, str]:
    for factor, unit in ((1.0, "J"), (1e-3, "mJ"), (1e-6, r"$\mu$J"), (1e-9, "nJ")):
        if scale >= 0.5 * factor:
            return factor, unit
    return 1e-9, "nJ"


def plot_energy(traj: Trajectory, ax: "Axes | None" = None, *, legend: bool | str = "auto",
                dissipation_detail: bool = False, fed_axis: bool = True) -> "Axes":
    """The energy budget against time.

    Changes of the stored terms (kinetic, gravitational, axial, bending, contact) and of
    their total, the energy put in (work of the feed + energy of inserted particles), the
    cumulative dissipation and the residual  dE_stored - (W_in - D)  (the integration error).
    With ``dissipation_detail`` each dissipation channel is drawn too; ``legend="outside"``
    puts the legend to the right of the axes (the default on a new figure), True inside.  Faint vertical lines mark the touchdowns.
    """
    with _styled(ax):
        return _plot_energy(**locals())


def _plot_energy(traj: Trajectory, ax: "Axes | None" = None, *, legend: bool | str = "auto",
                dissipation_detail: bool = False, fed_axis: bool = True) -> "Axes":
    if legend == "auto":
        legend = "outside" if ax is None else True
    ax = _new_axes(ax, (5.0, 3.0))
    e = traj.energy
    t = np.asarray(traj.time)
    zero = np.zeros_like(t)
    get = lambda k: np.asarray(e.get(k, zero), dtype=float)  # noqa: E731
    curves: list[tuple[str, np.ndarray, dict]] = []
    for label, keys, style in _STORED:
        if not any(k in e for k in keys):
            continue
        y = sum(get(k) for k in keys)
        y = y - y[0]
        if np.any(y != 0):
            curves.append((label, y, dict(lw=0.9, **style)))
    stored = get("stored_total") - get("stored_total")[0]
    w_in = get("input_total") if "input_total" in e else get("work_boundary") + get("energy_inserted")
    diss = get("dissipated_total")
    resid = get("residual") if "residual" in e else stored - (w_in - diss)
    curves += [
        (r"$\Delta E_\mathrm{stored}$", stored, dict(color="k", lw=1.6)),
        (r"$W_\mathrm{in}$ (input)", w_in, dict(color="k", lw=1.3, ls="--")),
        (r"$D$ (dissipated)", diss, dict(color="#c0392b", lw=1.6)),
    ]
    if dissipation_detail:
        for k in sorted(e):
            if k.startswith("dissipated_") and k != "dissipated_total" and np.any(get(k)):
                name = k.removeprefix("dissipated_").replace("_", " ")
                curves.append((f"$D$: {name}", get(k), dict(color="#c0392b", lw=0.7, ls=":")))
    curves.append((r"residual", resid, dict(color="0.45", lw=1.0, ls="-.")))
    scale = max((float(np.max(np.abs(y))) for _, y, _ in curves if len(y)), default=1.0)
    factor, unit = _energy_unit(scale)
    for label, y, style in curves:
        ax.plot(t, y / factor, label=label, **style)
    ax.axhline(0.0, color="0.75", lw=0.6, zorder=0)
    for td in traj.touchdown_time:
        ax.axvline(td, color="0.85", lw=0.6, ls=":", zorder=0)
    ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    ax.set_xlabel(r"$t$ (s)")
    ax.set_ylabel(f"energy ({unit})")
    if fed_axis:
        _fed_axis(ax, traj, "top", r"fed length / $l_c$")
        ax.tick_params(axis="x", which="both", top=False)
    if legend == "outside":
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), handlelength=1.8,
                  borderaxespad=0.0)
    elif legend:
        ax.legend(loc="best", ncol=2, handlelength=1.8, columnspacing=1.0)
    return ax


# --------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------

@contextmanager
def _atomic(path: Path) -> Iterator[Path]:
    """A temporary path next to ``path`` (same suffix) that is renamed onto it on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _agg_figure(figsize: tuple[float, float], dpi: float) -> "Figure":
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def default_snapshot_frames(traj: Trajectory, n: int = 8) -> list[int]:
    """The frames of the snapshot panel: the formation of the first fold, from the start to
    the first touchdown (the fold closing on the ground, curve 6 of Fig. 4) when the run got
    that far, else the whole run."""
    t = np.asarray(traj.time)
    if len(traj.touchdown_time):
        after = np.nonzero(t >= traj.touchdown_time[0])[0]
        t_end = float(t[after[0]]) if len(after) else float(t[-1])
        return frames_evenly(traj, n, (float(t[0]), t_end))
    return frames_evenly(traj, n)


def plot_run(run_dir: Path | str, out_png: Path | str | None = None, *,
             times: Sequence[float] | None = None, n: int = 8, dpi: float = 200) -> Path:
    """Write the run's figure (default ``DIR/snapshots.png``); returns its path.

    (a) snapshots (the frames nearest ``times`` [s], or ``n`` frames over the formation of
    the first fold), (b) the final configuration with the touchdown points, (c) the energy
    budget.  Panels (a) and (b) share the length scale.
    """
    import matplotlib as mpl

    run_dir, traj = open_run(run_dir)
    out = Path(out_png) if out_png is not None else run_dir / SNAPSHOTS_PNG
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ParameterError("--snapshots", n, "a positive integer")
    frames = frames_at(traj, times) if times is not None else default_snapshot_frames(traj, n)
    last = len(traj) - 1
    (xa0, xa1), (y0, y1) = _limits(traj, extent(traj, frames))
    (xb0, xb1), (yb0, yb1) = _limits(traj, extent(traj, [last]))
    y0, y1 = min(y0, yb0), max(y1, yb1)
    wa, wb = xa1 - xa0, xb1 - xb0
    # a fixed layout (inches) in which (a) and (b) have the same length scale
    fig_h, bottom, h_top = 3.5, 0.45, 0.62
    scale = (fig_h - bottom - h_top) / (y1 - y0)  # inches per l_c
    left, gap_cb, w_cb, gap_b, gap_c, w_c, w_leg = 0.48, 0.48, 0.07, 0.72, 0.62, 2.5, 1.2
    widths = [left, scale * wa, gap_cb, w_cb, gap_b, scale * wb, gap_c, w_c, w_leg]
    fig_w = sum(widths)
    edges = np.cumsum([0.0] + widths) / fig_w
    box = lambda i, b, t: [edges[i], b / fig_h, edges[i + 1] - edges[i], (t - b) / fig_h]  # noqa: E731
    with mpl.rc_context(STYLE):
        fig = _agg_figure((fig_w, fig_h), dpi)
        fig.set_layout_engine("none")
        top = fig_h - h_top
        ax_a = fig.add_axes(box(1, bottom, top))
        cax = fig.add_axes(box(3, bottom + 0.05 * (top - bottom), top - 0.05 * (top - bottom)))
        ax_b = fig.add_axes(box(5, bottom, top))
        ax_c = fig.add_axes(box(7, bottom, top - 0.2))
        plot_snapshots(traj, ax_a, frames=frames, limits=False, cax=cax)
        plot_final(traj, ax_b, frame=last, limits=False, info=False)
        for ax, (x0, x1) in ((ax_a, (xa0, xa1)), (ax_b, (xb0, xb1))):
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
        ax_b.set_ylabel("")  # the same scale as (a)
        plot_energy(traj, ax_c, legend="outside")
        ta, tb = traj.time[frames[0]], traj.time[frames[-1]]
        ax_a.set_title(rf"$\bf (a)$ snapshots" + "\n" + rf"${ta:.3g} \leq t \leq {tb:.3g}$ s",
                       loc="left", pad=3)
        fed_b = fed_length(traj, np.array([traj.time[last]]))[0] / length_scale(traj)
        text_b = rf"$\bf (b)$ $t = {traj.time[last]:.3g}$ s"
        if math.isfinite(fed_b):
            text_b += "\n" + rf"fed ${fed_b:.3g}\,l_c$"
        ax_b.set_title(text_b, loc="left", pad=3)
        ax_c.set_title(r"$\bf (c)$ energy budget", loc="left", pad=3)
        fig.suptitle(describe(traj), fontsize=8.5, y=1.0 - 0.06 / fig_h, va="top")
        with _atomic(out) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)
    return out


def _ffmpeg_available() -> bool:
    try:
        import imageio_ffmpeg

        return bool(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError, OSError):
        return False


def animate_run(run_dir: Path | str, out: Path | str | None = None, fps: float = 30,
                fmt: str | None = None, max_frames: int = 600, *, dpi: float = 150,
                progress: bool = False) -> Path:
    """Write an animation of the folding (default ``DIR/folding.mp4``); returns its path.

    ``fmt`` is "mp4" or "gif" (default: from ``out``'s suffix, else mp4); without ffmpeg an
    mp4 falls back to a GIF, with a message on stderr.  At most ``max_frames`` frames, evenly
    spaced over the run; the axis limits are fixed from all the trajectory's frames.
    """
    import matplotlib as mpl

    run_dir, traj = open_run(run_dir)
    if fmt is None:
        suffix = Path(out).suffix.lower().lstrip(".") if out is not None else ""
        fmt = suffix if suffix in FORMATS else "mp4"
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise ParameterError("--format", fmt, "mp4 or gif")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ParameterError("--fps", fps, "a positive number of frames per second")
    if not (isinstance(max_frames, (int, np.integer)) and max_frames >= 1):
        raise ParameterError("--max-frames", max_frames, "a positive integer")
    path = Path(out) if out is not None else run_dir / f"{ANIMATION}.{fmt}"
    if path.suffix == "":
        path = path.with_suffix(f".{fmt}")
    elif path.suffix.lower() != f".{fmt}":
        raise ParameterError("--out", str(out), f"a .{fmt} file", "the name does not match the format")
    if fmt == "mp4" and not _ffmpeg_available():
        path = path.with_suffix(".gif")
        print(f"sheetfold: ffmpeg is not available (install imageio-ffmpeg); writing a GIF "
              f"instead: {path}", file=sys.stderr)
        fmt = "gif"

    which = np.unique(np.linspace(0, len(traj) - 1, min(len(traj), max_frames)).round().astype(int))
    lc = length_scale(traj)
    fed = fed_length(traj) / lc
    (x0, x1), (y0, y1) = _limits(traj, extent(traj))

    from tqdm import tqdm

    with mpl.rc_context({**STYLE, "font.size": 9, "axes.labelsize": 10}):
        # pixel sizes that are multiples of 16 (H.264 macro blocks): no rescaling by ffmpeg
        height_in = 16 * round(4.8 * dpi / 16) / dpi
        width_in = float(np.clip(0.92 * height_in * (x1 - x0) / (y1 - y0) + 0.8, 3.2, 9.6))
        width_in = 16 * round(width_in * dpi / 16) / dpi
        fig = _agg_figure((width_in, height_in), dpi)
        ax = fig.add_subplot()
        draw_scene(ax, traj)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        _label_axes(ax)
        fig.suptitle(describe(traj), fontsize=7.5)
        (line,) = ax.plot([], [], color=SHEET_COLOR, lw=1.4, zorder=3, label="sheet")
        (marks,) = ax.plot([], [], ls="none", marker="o", ms=4, mfc="white", mec="#c0392b",
                           mew=1.0, zorder=4,
                           label="touchdowns" if len(traj.touchdown_index) else "_touchdowns")
        ax.legend(loc="upper right", handlelength=1.2)
        label = ax.text(0.03, 0.97, "", transform=ax.transAxes, ha="left", va="top")
        moving = (line, marks, label)
        for artist in moving:
            artist.set_animated(True)
        canvas = fig.canvas
        canvas.draw()  # the static parts once; each frame redraws only the moving artists
        background = canvas.copy_from_bbox(fig.bbox)

        def render(k: int, pos: np.ndarray) -> np.ndarray:
            xy = pos / lc
            line.set_data(xy[:, 0], xy[:, 1])
            sel = (traj.touchdown_time <= traj.time[k] + 1e-12) & (traj.touchdown_index < len(xy))
            idx = traj.touchdown_index[sel]
            marks.set_data(xy[idx, 0], xy[idx, 1])
            text = rf"$t$ = {traj.time[k]:.4f} s"
            if math.isfinite(fed[k]):
                text += "\n" + rf"fed length = {fed[k]:.2f} $l_c$"
            label.set_text(text)
            canvas.restore_region(background)
            for artist in moving:
                ax.draw_artist(artist)
            return np.asarray(canvas.buffer_rgba())[..., :3].copy()

        bar = tqdm(total=len(which), desc=f"rendering {path.name}", unit="frame",
                   disable=not progress, file=sys.stderr, dynamic_ncols=True, mininterval=0.5)
        try:
            with _atomic(path) as tmp:
                if fmt == "mp4":
                    _write_mp4(tmp, render, traj, which, fps, bar)
                else:
                    _write_gif(tmp, render, traj, which, fps, bar)
        finally:
            bar.close()
    return path


def _write_mp4(tmp: Path, render, traj: Trajectory, which, fps: float, bar) -> None:
    import imageio.v2 as iio

    writer = iio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                            pixelformat="yuv420p", quality=8, macro_block_size=16,
                            ffmpeg_log_level="error")
    try:
        for k, (_, pos) in zip(which, traj.frames(list(which))):
            writer.append_data(render(int(k), pos))
            bar.update()
    finally:
        writer.close()


def _write_gif(tmp: Path, render, traj: Trajectory, which, fps: float, bar) -> None:
    from PIL import Image

    images = []  # palette images (1 byte per pixel) keep long GIFs' memory modest
    for k, (_, pos) in zip(which, traj.frames(list(which))):
        rgb = Image.fromarray(render(int(k), pos))
        images.append(rgb.convert("P", palette=Image.Palette.ADAPTIVE, colors=128))
        bar.update()
    duration = max(20, int(round(1000.0 / fps / 10.0)) * 10)  # GIF delays are in 1/100 s
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=duration, optimize=False, disposal=1)


# --------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------

def cmd_plot(args: argparse.Namespace) -> int:
    out = plot_run(args.dir, args.out, n=args.snapshots,
                   times=args.times if args.times else None)
    if not args.quiet:
        print(out)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    out = animate_run(args.dir, args.out, fps=args.fps, fmt=args.format,
                      max_frames=args.max_frames, progress=not args.quiet)
    if not args.quiet:
        print(out)
    return 0


def register(subparsers: "argparse._SubParsersAction") -> None:
    """Add ``plot`` and ``animate`` to the ``sheetfold`` command line."""
    p = subparsers.add_parser(
        "plot", help="draw a run's snapshots, final shape and energy budget (DIR/snapshots.png)",
        description="Draw snapshots (x/l_c, y/l_c, coloured by time), the final configuration "
                    "and the energy budget of a run from DIR/trajectory.h5.")
    p.add_argument("dir", metavar="DIR", help="run folder (with trajectory.h5)")
    p.add_argument("--out", metavar="PNG", default=None, help="output file (default DIR/snapshots.png)")
    p.add_argument("--snapshots", type=int, default=8, metavar="N",
                   help="number of snapshots over the first fold (default 8)")
    p.add_argument("--times", type=float, nargs="+", metavar="T", default=None,
                   help="draw the frames nearest these times [s] instead")
    p.add_argument("--quiet", action="store_true", help="do not print the output path")
    p.set_defaults(func=cmd_plot)

    p = subparsers.add_parser(
        "animate", help="animate a run's folding (DIR/folding.mp4 or .gif)",
        description="Render the folding from DIR/trajectory.h5 as an MP4 (ffmpeg via "
                    "imageio-ffmpeg) or a GIF, with fixed nondimensional axes.")
    p.add_argument("dir", metavar="DIR", help="run folder (with trajectory.h5)")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="output file (default DIR/folding.mp4 or DIR/folding.gif)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="mp4 or gif (default: from --out, else mp4)")
    p.add_argument("--max-frames", type=int, default=600, metavar="N",
                   help="at most N frames, evenly spaced over the run (default 600)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no output path")
    p.set_defaults(func=cmd_animate)
