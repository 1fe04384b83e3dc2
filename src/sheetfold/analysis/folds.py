"""Folds: touchdowns, the sheet of each fold, its side, size and contact morphology, steady state.

Definitions (docs/fold_analysis.md gives the reasons and a figure on a simulated fold):

* **Touchdown**: the first contact of a new contact region, i.e. a particle that first
  touches the ground more than ``TOUCH_GAP_LC`` l_c of sheet beyond every particle landed so
  far (the kernel logs these at every step; :func:`detect_touchdowns` applies the same rule
  to stored frames, with "touches" meaning ``y < contact_height``).
* **Fold j** is the sheet laid between two successive touchdowns: particles
  ``first = b[j] .. last = b[j+1]`` with ``b = [0, i_1, i_2, ...]`` (``i_k`` the touchdown
  particles; fold 0 starts at the free lower end and is the start-up fold).  The touchdown
  ``i_{j+1}`` *closes* fold j: the descending sheet comes down and the fold is a closed loop.
* **l_f** (``fold_length``) = ``(last - first) a0``, the rest length of sheet consumed by the
  fold (half a period of the alternating pattern; docs/paper-notes.md).
* **Footprints**: the x where the fold began (particle ``first``) and where it closed
  (``last``), each when that particle touched down; their midpoint is the fold's **centre
  line**.  The **far end** is the fold particle farthest from the centre line.
* **side**: +1 (right) / -1 (left) as the far end lies right / left of the feed line.
* **w_f** (``fold_width``): from the centre line to the far end.  ``loop_width`` (from the
  closing footprint), ``width_from_feed`` (from the feed line) and ``span`` are kept too.
* **h_f** (``fold_height``): the highest point of the fold above the ground, ``max y``.
* **contact_length**: the longest run of consecutive fold particles all below
  ``contact_height`` (default 0.01 l_c), as sheet length ``(m - 1) a0``;
  **morphology** "line" if it exceeds ``line_contact`` (default 0.5 l_c), else "point".
* **When**: each fold is sampled on every frame of its *window*, from the first frame at
  or after its closing touchdown up to the first frame at or after the next touchdown (the
  folds keep vibrating on the ground); w_f, h_f and the contact length are window means
  (``measure="window"``) or the closing-frame values (``measure="close"``); both are kept.
* **Steady state**: the first fold j >= 1 from which ``k`` successive folds have l_f, w_f
  and h_f each within ``tol`` (relative) of their mean over those k folds; the steady values
  are mean and standard deviation over folds j .. last complete one.  Fold 0 never counts.

The functions work on plain arrays (:func:`fold_geometry`, :func:`analyse_shape`,
:func:`detect_touchdowns`, :func:`detect_folds`, :func:`steady_state`) so synthetic shapes
can be analysed; :func:`summarise_run` is the hook ``simulate``/``sheetfold run`` call to put
``folds`` and ``steady`` into ``summary.json``.

This module gathers the analysis, which lives in one module per idea: :mod:`.thresholds`
(the constants above), :mod:`.touchdowns`, :mod:`.geometry` (one fold, one shape),
:mod:`.tracker` (the folds of a run, frame by frame), :mod:`.steady`, :mod:`.runs` (run
folders and the ``summary.json`` hook) and :mod:`.fold_figure` (the figure of
docs/fold_analysis.md); every public name is importable from here.
"""

from __future__ import annotations

from .fold_figure import plot_fold_definitions
from .geometry import analyse_shape, fold_geometry
from .runs import DEFINITIONS, analyse_run, summarise_run
from .steady import folds_agree, steady_state, steady_state_reached
from .thresholds import (CONTACT_HEIGHT_LC, LINE_CONTACT_LC, MEASURES, MIN_FOLD_LC, STEADY_K,
                         STEADY_TOL, TOUCH_GAP_LC)
from .touchdowns import contact_regions, detect_touchdowns
from .tracker import FoldTracker, detect_folds

__all__ = [
    "CONTACT_HEIGHT_LC", "DEFINITIONS", "FoldTracker", "LINE_CONTACT_LC", "MEASURES",
    "MIN_FOLD_LC", "STEADY_K", "STEADY_TOL", "TOUCH_GAP_LC", "analyse_run", "analyse_shape",
    "contact_regions", "detect_folds", "detect_touchdowns", "fold_geometry", "folds_agree",
    "plot_fold_definitions", "steady_state", "steady_state_reached", "summarise_run",
]


def _main(argv: list[str] | None = None) -> int:
    """``python -m sheetfold.analysis.folds RUN [--figure PNG --point-run RUN2 --contact-runs ...]``."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m sheetfold.analysis.folds",
                                 description="fold table and steady state of a run folder")
    ap.add_argument("run")
    ap.add_argument("--measure", choices=MEASURES, default="window")
    ap.add_argument("--figure", help="write the definitions figure to this PNG")
    ap.add_argument("--fold", type=int, default=None, help="fold to draw (default: first steady)")
    ap.add_argument("--point-run", default=None, help="second run for a point-contact panel")
    ap.add_argument("--point-fold", type=int, default=None)
    ap.add_argument("--contact-runs", nargs="*", default=[],
                    help="runs for the contact length vs l_f panel")
    args = ap.parse_args(argv)
    folds, steady = analyse_run(args.run, measure=args.measure)
    print(" j side  first-last  t_close   l_f    w_f    h_f  [h min-max]  contact  morph  "
          "complete   (lengths / l_c)")
    for f in folds:
        print(f"{f['index']:2d} {f['side_name']:5s} {f['first_particle']:5d}-{f['last_particle']:<5d}"
              f" {f['touchdown_time']:7.4f} {f['fold_length_lc']:6.2f} {f['fold_width_lc']:6.2f}"
              f" {f['fold_height_lc']:6.3f} [{f['fold_height_min_lc']:.2f}-"
              f"{f['fold_height_max_lc']:.2f}] {f['contact_length_lc']:6.2f}  {f['morphology']:5s}"
              f"  {f['complete']}")
    print(json.dumps(steady, indent=1))
    if args.figure:
        print("wrote", plot_fold_definitions(args.run, args.figure, fold=args.fold,
                                             point_run=args.point_run, point_fold=args.point_fold,
                                             contact_runs=args.contact_runs))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
