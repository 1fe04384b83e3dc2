"""The fold analysis of a run folder or an in-memory run, and the ``summary.json`` hook."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .laid_pattern import particles_removed, summarise as summarise_laid
from .pile import contact_distance, distance_from_config
from .regime import of_run as regime_of_run
from .thresholds import CONTACT_HEIGHT_LC, GEOMETRY_KEYS, LINE_CONTACT_LC, STEADY_K, STEADY_TOL
from .tracker import FoldTracker


def analyse_run(out_dir: Path | str | None = None, frames: Any = None,
                summary: dict | None = None, *, measure: str = "window", k: int = STEADY_K,
                tol: float = STEADY_TOL, **options: Any
                ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(folds, steady) of a run folder ``out_dir``, or of in-memory ``frames`` + ``summary``.

    ``options`` go to :class:`FoldTracker` (contact_height, line_contact, min_fold, x_feed;
    ``pile`` defaults to the run's self-contact distance, None without self-contact).
    """
    tracker = track_run(out_dir, frames, summary, measure=measure, **options)
    return tracker.folds(), tracker.steady(k=k, tol=tol)


def track_run(out_dir: Path | str | None = None, frames: Any = None,
              summary: dict | None = None, *, measure: str = "window", **options: Any
              ) -> FoldTracker:
    """The :class:`FoldTracker` fed every frame of a run (see :func:`analyse_run`)."""
    from ..io import Trajectory

    if out_dir is not None:
        traj = Trajectory(out_dir)
        a0 = float(traj.attrs["spacing"])
        l_c = float(traj.attrs["gravitobending_length"])
        t_td, i_td = traj.touchdown_time, traj.touchdown_index
        seq = traj.frames()
        removed = particles_removed(traj.energy, len(traj))
        pile = distance_from_config(traj.attrs.get("config"))
    else:
        summary = summary or {}
        a0 = float(summary["parameters"]["numerics"]["spacing"])
        l_c = float(summary["derived"]["gravitobending_length"])
        t_td = getattr(frames, "touchdown_time", None)
        i_td = getattr(frames, "touchdown_index", None)
        if i_td is None and "touchdown_particles" in summary.get("folds", {}):
            t_td = summary["folds"]["touchdown_times"]
            i_td = summary["folds"]["touchdown_particles"]
        seq = zip(frames.time, frames.positions)
        removed = particles_removed(frames.energy, len(frames))
        pile = contact_distance(summary.get("parameters"))
    options.setdefault("pile", pile)
    tracker = FoldTracker(a0, l_c, measure=measure, **options)
    for frame, (t, pos) in enumerate(seq):
        gone = removed[frame]
        if gone:  # a belt carried the front off: the log's indices are global
            pos = np.vstack([np.full((gone, 2), np.nan), pos])
        tracker.update(float(t), pos, t_td, i_td)
    return tracker


def summarise_run(out_dir: Path | str | None, frames: Any, summary: dict) -> dict[str, Any]:
    """The ``simulate(..., analyse=)`` hook: ``folds`` (extended) and ``steady`` for summary.json.

    ``steady`` is judged with the run's ``run.steady_folds`` successive folds (3 when the
    summary has none), the criterion an ``until = "steady"`` run stopped on.

    Keeps the kernel's ``folds`` keys (touchdowns, touchdown_times, touchdown_particles) and
    adds ``list`` (one dict per fold, see :func:`detect_folds`), ``n_folds`` and the
    definitions used; ``regime`` labels the folds after the start-up (``analysis.regime``)
    and, on a belt, ``laid_pattern`` describes the sheet laid.  An analysis failure does
    not lose the run's summary: it is reported (under ``folds["error"]`` for the fold
    analysis) and in ``warnings``.
    """
    base = dict((summary or {}).get("folds", {}))
    try:
        tracker = track_run(out_dir, frames, summary)
        # the run's own criterion (``run.steady_folds``: where ``until = "steady"`` stopped)
        k = ((summary or {}).get("parameters") or {}).get("run", {}).get("steady_folds", STEADY_K)
        folds, steady, pile = tracker.folds(), tracker.steady(k=int(k)), tracker.pile_summary()
    except Exception as e:  # noqa: BLE001 - the run's summary must still be written
        msg = f"fold analysis failed: {type(e).__name__}: {e}"
        base.update(list=[], n_folds=0, error=msg)
        return {"folds": base,
                "steady": {"reached": False, "n_folds": 0, "steady_from_fold": None,
                           "morphology": None,
                           **{key + s: None for key in GEOMETRY_KEYS
                              for s in ("", "_lc", "_std", "_std_lc")}},
                "warnings": list((summary or {}).get("warnings", [])) + [msg]}
    base["list"] = folds
    base["n_folds"] = len(folds)
    base["definitions"] = DEFINITIONS
    if pile is not None:  # self-contact: the touchdowns on the pile too, the final pile
        base["pile"] = pile
        base["definitions"] = {**DEFINITIONS, **PILE_DEFINITIONS}
    out = {"folds": base, "steady": steady}
    failures = []
    for name, what, entry in (
            # (with self-contact judged on the touchdowns on the pile too)
            ("regime", "regime", lambda: regime_of_run(folds, {**(summary or {}), **out})),
            ("laid_pattern", "laid-pattern", lambda: summarise_laid(out_dir, frames, summary))):
        try:
            value = entry()
        except Exception as e:  # noqa: BLE001 - the run's summary must still be written
            failures.append(f"{what} analysis failed: {type(e).__name__}: {e}")
            continue
        if value is not None:  # (no laid pattern on a still floor)
            out[name] = value
    if failures:  # warnings, as the fold analysis's own failure
        out["warnings"] = list((summary or {}).get("warnings", [])) + failures
    return out


#: What the numbers in summary.json mean (docs/fold_analysis.md has the reasons).
DEFINITIONS = {
    "fold": "sheet between successive touchdowns (new contact regions); fold 0, from the "
            "lower end, is the start-up fold",
    "fold_length": "rest length of that sheet, (last - first particle) a0",
    "side": "+1 (right) / -1 (left) of the feed line at the fold's far end",
    "fold_width": "max |x - x_feed| over the fold: feed line to the far end",
    "fold_height": "max y over the fold",
    "contact_length": f"longest run of the fold's sheet with y < {CONTACT_HEIGHT_LC} l_c",
    "morphology": f"line if contact_length > {LINE_CONTACT_LC} l_c, else point",
    "measured": "mean over the fold's window: the frames from the one at or after the "
                "touchdown that closes it to the one before the next fold closes "
                "(*_close_lc: the closing frame alone)",
    "doc": "docs/fold_analysis.md",
}

#: What the pile's entries mean (with self-contact; docs/fold_analysis.md, "The pile").
PILE_DEFINITIONS = {
    "touchdown": "with self-contact, read from the frames: a particle more than l_c/4 of "
                 "sheet beyond every landed one first comes within D + contact height of the "
                 "sheet laid so far (pile) or below the contact height (ground); "
                 "folds.pile.touchdown_* (the kernel's touchdown_* are ground contacts only)",
    "fold_height": "max over the fold of y less the surface under it (the laid sheet's top "
                   "+ D, or the ground)",
    "contact_length": f"longest run of the fold's sheet within {CONTACT_HEIGHT_LC} l_c of "
                      "the surface under it",
    "pile_height": "the top of the surface under the fold (0: the ground)",
    "fold_top": "max y over the fold (from the ground)",
    "final_max_height": "the laid sheet's upper surface (midline top + D) on the last frame: "
                        "its max; final_mean_height its mean over the laid sheet's x extent",
}
