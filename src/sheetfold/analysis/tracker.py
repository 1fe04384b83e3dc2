"""The folds of a run, frame by frame: :class:`FoldTracker` and :func:`detect_folds`."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .geometry import fold_geometry
from .pile import pile_profile, surface_under
from .steady import steady_state, steady_state_reached
from .thresholds import (CONTACT_HEIGHT_LC, LINE_CONTACT_LC, MEASURES, MIN_FOLD_LC, STEADY_K,
                         STEADY_TOL)
from .touchdowns import TouchdownDetector


#: window-averaged quantities of a fold (the rest are fixed when it closes)
_AVERAGED = ("fold_width", "fold_height", "contact_length", "contact_total", "loop_width",
             "width_from_feed", "span")
#: and with a pile (self-contact): the surface under the fold, the fold's top above y = 0
_PILE_AVERAGED = ("pile_height", "fold_top")


class FoldTracker:
    """Folds of a run, fed one frame at a time (post-processing or inside a run loop).

    ``update(t, positions, touchdown_times, touchdown_index)`` takes each stored frame in
    order with the kernel's touchdown log so far (or none: touchdowns are then detected from
    the frames).  Fold j closes at the touchdown ``i_{j+1}``; its geometry is sampled on
    every frame from the first one at or after that touchdown (the *closing frame*) up to,
    not including, the first one at or after the next touchdown (the fold's *window*: one
    fold period, during which it is the newest closed fold).  ``measure="window"`` reports
    the window means of w_f, h_f and the contact length (the folds on the ground keep
    vibrating, see docs/fold_analysis.md); ``measure="close"`` the closing-frame values.
    Both are kept in every fold dict (``*_close``, ``*_min``, ``*_max``).

    :meth:`folds` lists the folds closed so far; ``complete`` is False for the last one
    while its window is still open.  :meth:`steady` and :meth:`steady_reached` apply
    :func:`steady_state` / :func:`steady_state_reached` to the complete folds.

    ``pile`` (the self-contact distance D [m]; None without self-contact) makes the
    analysis learn the pile (:mod:`.pile`): touchdowns are then detected from the frames,
    on the ground or on the sheet already laid (the kernel's log, of ground contacts
    alone, is not used), and each fold is measured from the surface it lies on.
    """

    def __init__(self, spacing: float, l_c: float, *, measure: str = "window",
                 x_feed: float = 0.0, contact_height: float | None = None,
                 line_contact: float | None = None, min_fold: float | None = None,
                 pile: float | None = None):
        if measure not in MEASURES:
            raise ValueError(f"measure must be one of {MEASURES}, not {measure!r}")
        self.spacing, self.l_c, self.measure = float(spacing), float(l_c), measure
        self.x_feed = x_feed
        self.contact_height = CONTACT_HEIGHT_LC * l_c if contact_height is None else contact_height
        self.line_contact = LINE_CONTACT_LC * l_c if line_contact is None else line_contact
        self.min_n = (MIN_FOLD_LC * l_c if min_fold is None else min_fold) / spacing
        self.pile = pile
        self._averaged = _AVERAGED + (_PILE_AVERAGED if pile is not None else ())
        self._detector: TouchdownDetector | None = None
        self._last: np.ndarray | None = None  # the latest frame (the final pile)
        self._consumed = 0  # kernel touchdowns taken so far
        self._start: tuple[float | None, int] = (None, 0)  # (time, particle) of the open fold
        self._folds: list[dict[str, Any]] = []
        self._acc: list[dict[str, Any]] = []
        self.dropped: list[tuple[float, int]] = []  #: touchdowns closing too short a fold
        self.frames_seen = 0

    # -- input
    def update(self, t: float, positions: np.ndarray, touchdown_times: Sequence[float] | None = None,
               touchdown_index: Sequence[int] | None = None) -> None:
        pos = np.asarray(positions, dtype=float)
        if self._start[0] is None:
            self._start = (float(t), 0)
            self._x0 = float(pos[0, 0])
        if touchdown_index is None or self.pile is not None:
            if self._detector is None:
                self._detector = TouchdownDetector(self.spacing, self.l_c, self.contact_height,
                                                   pile=self.pile)
            new = self._detector.update(t, pos)
        else:
            new = []
            while (self._consumed < len(touchdown_index)
                   and float(touchdown_times[self._consumed]) <= t + 1e-12):
                new.append((float(touchdown_times[self._consumed]),
                            int(touchdown_index[self._consumed])))
                self._consumed += 1
        for td in new:
            self._touchdown(*td)
        # the open windows: each fold from its closing frame to the next fold's closing frame
        for j, acc in enumerate(self._acc):
            if acc["done"]:
                continue
            closed_by_next = j + 1 < len(self._acc)
            if closed_by_next and acc["n"] > 0:
                acc["done"] = True
                continue
            self._sample(j, t, pos)
            if closed_by_next:  # both touchdowns fell between two frames: one sample
                acc["done"] = True
        self.frames_seen += 1
        if self.pile is not None:
            self._last = pos

    def _touchdown(self, t: float, i: int) -> None:
        t0, first = self._start
        if i - first < self.min_n:
            self.dropped.append((t, i))
            return
        self._folds.append({"index": len(self._folds), "first_particle": first,
                            "last_particle": i, "start_time": t0, "touchdown_time": t,
                            "fold_length": (i - first) * self.spacing,
                            "fold_length_lc": (i - first) * self.spacing / self.l_c})
        if self.pile is not None:  # what the closing touchdown landed on
            self._folds[-1]["closed_on"] = next(
                on for _, k, on in reversed(self._detector.log) if k == i)
        self._acc.append({"n": 0, "done": False, "sum": dict.fromkeys(self._averaged, 0.0),
                          "min": {}, "max": {}, "close": None, "t0": None, "t1": None,
                          "footprints": None})
        self._start = (t, i)

    def _sample(self, j: int, t: float, pos: np.ndarray) -> None:
        f, acc = self._folds[j], self._acc[j]
        if f["last_particle"] >= len(pos):
            return
        if acc["footprints"] is None:
            # where the fold began (the previous fold's closing footprint, or the lower end
            # at the start) and where it closed: x when those particles touched down
            if j == 0:
                x_first = self._x0
            elif self._acc[j - 1]["footprints"] is not None:
                x_first = self._acc[j - 1]["footprints"][1]
            else:
                x_first = float(pos[f["first_particle"], 0])
            acc["footprints"] = (x_first, float(pos[f["last_particle"], 0]))
        g = fold_geometry(pos, f["first_particle"], f["last_particle"], self.spacing, self.l_c,
                          x_feed=self.x_feed, footprints=acc["footprints"],
                          ground=self._surface(pos, f["first_particle"], f["last_particle"]),
                          contact_height=self.contact_height, line_contact=self.line_contact)
        if acc["close"] is None:
            acc["close"] = {**g, "time": float(t), "frame": self.frames_seen}
            acc["t0"] = float(t)
        acc["t1"] = float(t)
        acc["n"] += 1
        for key in self._averaged:
            v = g[key]
            acc["sum"][key] += v
            acc["min"][key] = min(acc["min"].get(key, math.inf), v)
            acc["max"][key] = max(acc["max"].get(key, -math.inf), v)

    # -- output
    def folds(self) -> list[dict[str, Any]]:
        """The folds closed so far (dicts, JSON-ready); see :func:`detect_folds`."""
        out = []
        for f, acc in zip(self._folds, self._acc):
            if acc["n"] == 0:
                continue
            c = acc["close"]
            d = dict(f)
            d["side"] = c["side"]
            d["side_name"] = "right" if c["side"] > 0 else "left"
            d["measure"] = self.measure
            d["complete"] = bool(acc["done"])
            d["measured_from"], d["measured_to"], d["n_samples"] = acc["t0"], acc["t1"], acc["n"]
            d["closing_frame"] = c["frame"]
            for key in self._averaged:
                mean = acc["sum"][key] / acc["n"]
                v = c[key] if self.measure == "close" else mean
                d[key], d[key + "_lc"] = v, v / self.l_c
                d[key + "_close_lc"] = c[key] / self.l_c
                d[key + "_window_lc"] = mean / self.l_c
                if key in ("fold_width", "fold_height", "contact_length"):
                    d[key + "_min_lc"] = acc["min"][key] / self.l_c
                    d[key + "_max_lc"] = acc["max"][key] / self.l_c
            d["morphology"] = "line" if d["contact_length"] > self.line_contact else "point"
            d["morphology_close"] = c["morphology"]
            d["footprints"], d["x_centre"] = list(acc["footprints"]), c["x_centre"]
            d["far_end_close"], d["top_close"] = c["far_end"], c["top"]
            out.append(d)
        return out

    def _surface(self, pos: np.ndarray, first: int, last: int) -> float | np.ndarray:
        """The ground (0) or, with a pile, the surface under each of the fold's particles:
        the sheet laid before it, less the ``gap`` particles it rises from."""
        if self.pile is None:
            return 0.0
        seg = pos[first:last + 1]
        laid = pos[: max(0, first - self._detector.gap) + 1]
        return surface_under(seg[:, 0], seg[:, 1], laid, self.pile)

    def pile_summary(self) -> dict[str, Any] | None:
        """The pile of the latest frame and the touchdowns by what they landed on (None
        without a pile): the ``folds["pile"]`` block of summary.json."""
        if self.pile is None or self._detector is None:
            return None
        log = self._detector.log
        top = self._detector.top
        final = pile_profile(self._last[: top + 1], self.spacing, self.pile)
        out = {"contact_distance": self.pile,
               "touchdown_times": [t for t, _, _ in log],
               "touchdown_particles": [i for _, i, _ in log],
               "touchdown_on": [w for _, _, w in log],
               "touchdowns_ground": sum(w == "ground" for _, _, w in log),
               "touchdowns_pile": sum(w == "pile" for _, _, w in log),
               "top_landed": int(top)}
        for key in ("max_height", "mean_height"):
            out["final_" + key], out["final_" + key + "_lc"] = final[key], final[key] / self.l_c
        out["final_x_min"], out["final_x_max"] = final["x_min"], final["x_max"]
        return out

    def steady(self, k: int = STEADY_K, tol: float = STEADY_TOL, skip: int = 1) -> dict[str, Any]:
        return steady_state(self.folds(), k=k, tol=tol, skip=skip, l_c=self.l_c)

    def steady_reached(self, k: int = STEADY_K, tol: float = STEADY_TOL, skip: int = 1) -> bool:
        return steady_state_reached(self.folds(), k=k, tol=tol, skip=skip)


def detect_folds(times: Sequence[float], positions_list: Sequence[np.ndarray] | Any,
                 spacing: float, l_c: float, *, touchdown_times: Sequence[float] | None = None,
                 touchdown_index: Sequence[int] | None = None, measure: str = "window",
                 x_feed: float = 0.0, contact_height: float | None = None,
                 line_contact: float | None = None, min_fold: float | None = None
                 ) -> list[dict[str, Any]]:
    """Folds of a time-ordered sequence of configurations (a :class:`FoldTracker` run).

    ``positions_list[k]`` is frame k (n_k, 2) [m] at ``times[k]``, or a callable
    ``k -> array``.  Touchdowns are the kernel's log if given, else detected from the frames.
    Each fold dict has ``index``, ``side`` (+1 right of the feed line, -1 left),
    ``side_name``, ``first_particle``, ``last_particle``, ``start_time``,
    ``touchdown_time`` (when it closed), ``fold_length``, ``fold_width``, ``fold_height``,
    ``contact_length``, ``loop_width``, ``span`` [m] and each ``*_lc``, ``morphology``,
    ``measure``, ``measured_from``, ``measured_to``, ``n_samples``, ``complete``, and the
    closing-frame values ``*_close_lc``, window means ``*_window_lc``, ``*_min_lc``,
    ``*_max_lc``.
    """
    tracker = FoldTracker(spacing, l_c, measure=measure, x_feed=x_feed,
                          contact_height=contact_height, line_contact=line_contact,
                          min_fold=min_fold)
    get = positions_list if callable(positions_list) else (lambda k: positions_list[k])
    for k, t in enumerate(times):
        tracker.update(float(t), get(k), touchdown_times, touchdown_index)
    return tracker.folds()
