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
matplotlib is imported lazily: importing this package (which the CLI always does) is cheap.

The package, by what each part draws: :mod:`.run_data` (the run folder, scales, frames),
:mod:`.axes` (style, scene, fed-length axis), :mod:`.shapes` (snapshots, final shape),
:mod:`.energy` (energy budget), :mod:`.figure` (``plot_run``), :mod:`.animation`
(``animate_run``), :mod:`.output` (Agg figures, atomic writes) and :mod:`.commands` (the
subcommands).  Every public name is importable from ``sheetfold.plotting``.
"""

from __future__ import annotations

from .animation import ANIMATION, FORMATS, animate_run
from .axes import SHEET_COLOR, STYLE, draw_scene
from .commands import cmd_animate, cmd_plot, register
from .energy import plot_energy
from .figure import SNAPSHOTS_PNG, default_snapshot_frames, plot_run
from .run_data import (describe, extent, fed_length, feed_height, frames_at, frames_evenly,
                       length_scale, open_run)
from .shapes import plot_final, plot_snapshots

__all__ = [
    "ANIMATION", "FORMATS", "SHEET_COLOR", "SNAPSHOTS_PNG", "STYLE", "animate_run",
    "cmd_animate", "cmd_plot", "default_snapshot_frames", "describe", "draw_scene", "extent",
    "fed_length", "feed_height", "frames_at", "frames_evenly", "length_scale", "open_run",
    "plot_energy", "plot_final", "plot_run", "plot_snapshots", "register",
]
