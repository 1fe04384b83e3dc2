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
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

#: A particle lies on the ground if y < CONTACT_HEIGHT_LC l_c (resting particles sit at a
#: penetration m g / k_c ~ 1e-11 l_c; a loop of radius R touching the ground at a point has
#: sheet below this height over only 2 sqrt(2 R y_c) ~ 0.2 l_c for R ~ l_c/2).
CONTACT_HEIGHT_LC = 0.01
#: Line contact if the sheet lying on the ground within the fold exceeds LINE_CONTACT_LC l_c.
LINE_CONTACT_LC = 0.5
#: A touchdown starts a contact region more than this much sheet beyond the last landed
#: particle (the kernel's rule, feeding.initial_state).
TOUCH_GAP_LC = 0.25
#: Touchdowns closing a fold shorter than this (in l_c) are dropped (merged into the next).
MIN_FOLD_LC = 0.5
#: Steady-state criterion: K successive folds within TOL (relative) of their mean.
STEADY_K = 3
STEADY_TOL = 0.05

MEASURES = ("window", "close")
_GEOMETRY = ("fold_length", "fold_width", "fold_height")


# ----------------------------------------------------------------------------- one fold

def fold_geometry(positions: np.ndarray, first: int, last: int, spacing: float, l_c: float, *,
                  x_feed: float = 0.0, footprints: tuple[float, float] | None = None,
                  ground: float = 0.0, contact_height: float | None = None,
                  line_contact: float | None = None) -> dict[str, Any]:
    """Side, l_f, w_f, h_f, contact length and morphology of particles ``first..last``.

    ``positions`` is one configuration (n, 2) [m]; ``spacing`` a0 and ``l_c`` in metres.
    ``footprints`` = (x where the fold began, x where it closed): the x of particles
    ``first`` and ``last`` when they touched down (default: their x in this configuration);
    their midpoint is the fold's centre line ``x_centre``.  ``contact_height`` and
    ``line_contact`` in metres (defaults ``CONTACT_HEIGHT_LC`` l_c, ``LINE_CONTACT_LC`` l_c).

    Returned lengths in metres and as ``*_lc``: ``fold_length`` (rest length), ``fold_width``
    (far end to centre line), ``fold_height`` (max y), ``loop_width`` (far end to the
    closing footprint), ``width_from_feed`` (far end to the feed line), ``span`` (x extent),
    ``contact_length`` (longest run on the ground), ``contact_total`` (all of it); ``side``
    +1/-1 for a far end right/left of the feed line; ``morphology`` "line"/"point".
    """
    pos = np.asarray(positions, dtype=float)
    if not (0 <= first < last < len(pos)):
        raise ValueError(f"fold particles {first}..{last} not within 0..{len(pos) - 1}")
    y_c = CONTACT_HEIGHT_LC * l_c if contact_height is None else contact_height
    l_line = LINE_CONTACT_LC * l_c if line_contact is None else line_contact
    seg = pos[first:last + 1]
    x = seg[:, 0]
    y = seg[:, 1] - ground
    x0, x1 = (float(x[0]), float(x[-1])) if footprints is None else map(float, footprints)
    x_c = 0.5 * (x0 + x1)
    far = int(np.argmax(np.abs(x - x_c)))
    dx = x[far] - x_feed
    side = (1 if dx > 0 else -1) if dx != 0 else (1 if x[far] >= x_c else -1)
    top = int(np.argmax(y))
    run, total = _contact_runs(y < y_c)
    contact_length = run * spacing
    g = {
        "side": side,
        "first_particle": int(first),
        "last_particle": int(last),
        "fold_length": (last - first) * spacing,
        "fold_width": float(abs(x[far] - x_c)),
        "fold_height": float(y[top]),
        "loop_width": float(abs(x[far] - x1)),
        "width_from_feed": float(abs(dx)),
        "span": float(x.max() - x.min()),
        "contact_length": contact_length,
        "contact_total": total * spacing,
        "morphology": "line" if contact_length > l_line else "point",
        "x_centre": x_c,
        "footprints": [x0, x1],
        "far_end": [float(seg[far, 0]), float(seg[far, 1])],
        "top": [float(seg[top, 0]), float(seg[top, 1])],
    }
    for key in _LENGTHS:
        g[key + "_lc"] = g[key] / l_c
    return g


_LENGTHS = ("fold_length", "fold_width", "fold_height", "loop_width", "width_from_feed", "span",
            "contact_length", "contact_total")


def _contact_runs(on: np.ndarray) -> tuple[int, int]:
    """(longest run, total) of segments with both ends on the ground, in segments."""
    both = on[1:] & on[:-1]
    if not both.any():
        return 0, 0
    # lengths of runs of True in ``both``
    padded = np.concatenate([[False], both, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    lengths = edges[1::2] - edges[::2]
    return int(lengths.max()), int(both.sum())


def contact_regions(positions: np.ndarray, spacing: float, l_c: float, *,
                    contact_height: float | None = None, ground: float = 0.0,
                    gap: float | None = None) -> np.ndarray:
    """Touchdown-like fold boundaries read from one configuration.

    The first particle of each run of ground-lying particles that starts more than ``gap``
    (default ``TOUCH_GAP_LC`` l_c) of sheet beyond the end of the previous run: where, on a
    shape laid down in index order, the sheet came down again.  The run at the lower end is
    not a boundary (fold 0 starts there).
    """
    pos = np.asarray(positions, dtype=float)
    y_c = CONTACT_HEIGHT_LC * l_c if contact_height is None else contact_height
    g = max(2, int(TOUCH_GAP_LC * l_c / spacing)) if gap is None else max(1, int(gap / spacing))
    on = np.flatnonzero(pos[:, 1] - ground < y_c)
    out = []
    top = 0
    for i in on:
        if i > top + g:
            out.append(int(i))
        top = max(top, int(i))
    return np.array(out, dtype=np.int64)


def analyse_shape(positions: np.ndarray, spacing: float, l_c: float, *,
                  touchdowns: Sequence[int] | None = None, x_feed: float = 0.0,
                  contact_height: float | None = None, line_contact: float | None = None,
                  min_fold: float | None = None) -> list[dict[str, Any]]:
    """The folds of one configuration: between successive touchdown particles.

    ``touchdowns`` (particle indices) default to :func:`contact_regions` of the shape.
    Every fold closed by a touchdown is returned (fold 0 from particle 0).
    """
    pos = np.asarray(positions, dtype=float)
    if touchdowns is None:
        touchdowns = contact_regions(pos, spacing, l_c, contact_height=contact_height)
    idx, _ = _clean_touchdowns(np.asarray(touchdowns, dtype=np.int64),
                               np.zeros(len(touchdowns)), spacing, l_c, min_fold)
    bounds = [0] + [int(i) for i in idx if i < len(pos)]
    folds = []
    for j in range(len(bounds) - 1):
        g = fold_geometry(pos, bounds[j], bounds[j + 1], spacing, l_c, x_feed=x_feed,
                          contact_height=contact_height, line_contact=line_contact)
        folds.append({"index": j, **g})
    return folds


# ----------------------------------------------------------------------------- sequences

class _TouchdownDetector:
    """The kernel's touchdown rule applied frame by frame (see :func:`detect_touchdowns`)."""

    def __init__(self, spacing: float, l_c: float, contact_height: float | None = None,
                 ground: float = 0.0, gap: float | None = None):
        self.y_c = CONTACT_HEIGHT_LC * l_c if contact_height is None else contact_height
        self.gap = (max(2, int(TOUCH_GAP_LC * l_c / spacing)) if gap is None
                    else max(1, int(gap / spacing)))
        self.ground = ground
        self.landed = np.zeros(0, dtype=bool)
        self.top = 0

    def update(self, t: float, pos: np.ndarray) -> list[tuple[float, int]]:
        pos = np.asarray(pos)
        if len(pos) > len(self.landed):
            self.landed = np.concatenate(
                [self.landed, np.zeros(len(pos) - len(self.landed), dtype=bool)])
        new = np.flatnonzero((pos[:, 1] - self.ground < self.y_c) & ~self.landed[: len(pos)])
        out = []
        for i in new:
            if i > self.top + self.gap:
                out.append((float(t), int(i)))
            self.top = max(self.top, int(i))
        self.landed[new] = True
        return out


def detect_touchdowns(times: Sequence[float], positions_list: Iterable[np.ndarray],
                      spacing: float, l_c: float, *, contact_height: float | None = None,
                      ground: float = 0.0, gap: float | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Touchdowns (times, particle indices) from stored frames, by the kernel's rule.

    A particle lands the first frame it is below ``contact_height``; a landing more than
    ``gap`` (default ``TOUCH_GAP_LC`` l_c) of sheet beyond the highest particle landed so
    far is a touchdown.  Particle 0 counts as landed from the start, like the kernel.
    Coarser in time than the kernel's log (frames, not steps).
    """
    det = _TouchdownDetector(spacing, l_c, contact_height, ground, gap)
    found = [td for t, pos in zip(times, positions_list) for td in det.update(t, pos)]
    return (np.array([t for t, _ in found], dtype=float),
            np.array([i for _, i in found], dtype=np.int64))


def _clean_touchdowns(index: np.ndarray, times: np.ndarray, spacing: float, l_c: float,
                      min_fold: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Drop touchdowns that close a fold shorter than ``min_fold`` (or go backwards)."""
    min_n = (MIN_FOLD_LC * l_c if min_fold is None else min_fold) / spacing
    keep_i, keep_t = [], []
    last = 0
    for i, t in zip(index, times):
        if i - last < min_n:
            continue
        keep_i.append(int(i))
        keep_t.append(float(t))
        last = int(i)
    return np.array(keep_i, dtype=np.int64), np.array(keep_t, dtype=float)


#: window-averaged quantities of a fold (the rest are fixed when it closes)
_AVERAGED = ("fold_width", "fold_height", "contact_length", "contact_total", "loop_width",
             "width_from_feed", "span")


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
    """

    def __init__(self, spacing: float, l_c: float, *, measure: str = "window",
                 x_feed: float = 0.0, contact_height: float | None = None,
                 line_contact: float | None = None, min_fold: float | None = None):
        if measure not in MEASURES:
            raise ValueError(f"measure must be one of {MEASURES}, not {measure!r}")
        self.spacing, self.l_c, self.measure = float(spacing), float(l_c), measure
        self.x_feed = x_feed
        self.contact_height = CONTACT_HEIGHT_LC * l_c if contact_height is None else contact_height
        self.line_contact = LINE_CONTACT_LC * l_c if line_contact is None else line_contact
        self.min_n = (MIN_FOLD_LC * l_c if min_fold is None else min_fold) / spacing
        self._detector: _TouchdownDetector | None = None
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
        if touchdown_index is None:
            if self._detector is None:
                self._detector = _TouchdownDetector(self.spacing, self.l_c, self.contact_height)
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

    def _touchdown(self, t: float, i: int) -> None:
        t0, first = self._start
        if i - first < self.min_n:
            self.dropped.append((t, i))
            return
        self._folds.append({"index": len(self._folds), "first_particle": first,
                            "last_particle": i, "start_time": t0, "touchdown_time": t,
                            "fold_length": (i - first) * self.spacing,
                            "fold_length_lc": (i - first) * self.spacing / self.l_c})
        self._acc.append({"n": 0, "done": False, "sum": dict.fromkeys(_AVERAGED, 0.0),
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
                          contact_height=self.contact_height, line_contact=self.line_contact)
        if acc["close"] is None:
            acc["close"] = {**g, "time": float(t), "frame": self.frames_seen}
            acc["t0"] = float(t)
        acc["t1"] = float(t)
        acc["n"] += 1
        for key in _AVERAGED:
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
            for key in _AVERAGED:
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


# ----------------------------------------------------------------------------- steady state

def _value(fold: Any, key: str) -> float:
    v = fold[key] if isinstance(fold, dict) else getattr(fold, key)
    return float(v)


def folds_agree(folds: Sequence[Any], tol: float = STEADY_TOL,
                keys: Sequence[str] = _GEOMETRY) -> bool:
    """Whether every fold's value of each key is within ``tol`` (relative) of their mean."""
    if len(folds) == 0:
        return False
    for key in keys:
        v = np.array([_value(f, key) for f in folds])
        m = v.mean()
        if not np.isfinite(m) or m == 0 or np.any(np.abs(v - m) > tol * abs(m)):
            return False
    return True


def _usable(folds: Sequence[Any], skip: int) -> list[Any]:
    """Folds after the first ``skip`` (by ``index`` if they have one) whose window is over."""
    out = []
    for n, f in enumerate(folds):
        d = f if isinstance(f, dict) else vars(f)
        if d.get("index", n) >= skip and d.get("complete", True):
            out.append(f)
    return out


def steady_state_reached(folds: Sequence[Any], k: int = STEADY_K, tol: float = STEADY_TOL,
                         skip: int = 1) -> bool:
    """Whether the last ``k`` complete folds (after the first ``skip``, start-up) agree.

    ``folds`` are dicts (or objects) with ``fold_length``, ``fold_width``, ``fold_height``
    in any one unit, in laying order (as :func:`detect_folds` or :meth:`FoldTracker.folds`
    give them); a fold whose ``complete`` is False is not counted.  Meant for a run loop
    that stops by itself (``[run] until = "steady"``): feed a :class:`FoldTracker` each
    frame and stop when this turns True.
    """
    usable = _usable(folds, skip)
    return len(usable) >= k and folds_agree(usable[-k:], tol)


def steady_state(folds: Sequence[dict[str, Any]], k: int = STEADY_K, tol: float = STEADY_TOL,
                 skip: int = 1, l_c: float | None = None) -> dict[str, Any]:
    """The steady-state block of ``summary.json``.

    Among the complete folds after the first ``skip``, ``steady_from_fold`` is the first
    fold j such that folds j..j+k-1 agree (:func:`folds_agree`); the values are mean and
    standard deviation (ddof=1) over folds j..last.  Not reached: ``reached`` False,
    ``steady_from_fold`` None and the values over all those folds (None if there are none).
    Never raises on short or empty lists.
    """
    folds = _usable(folds, skip)
    start = None
    for j in range(len(folds) - k + 1):
        if folds_agree(folds[j:j + k], tol):
            start = j
            break
    used = folds[start:] if start is not None else folds
    out: dict[str, Any] = {
        "reached": start is not None,
        "criterion": f"{k} successive complete folds (fold index >= {skip}) with l_f, w_f and "
                     f"h_f each within {100 * tol:g}% of their mean over those folds",
        "k": k, "tol": tol,
        "steady_from_fold": None if start is None else int(used[0].get("index", start + skip)),
        # when the first steady fold closed, and when the k-th agreeing fold's window ended
        "steady_from_time": None if start is None else used[0].get("touchdown_time"),
        "reached_at_time": None if start is None else folds[start + k - 1].get("measured_to"),
        "n_folds": len(used),
        "n_folds_considered": len(folds),
    }
    if l_c is None and used:
        l_c = used[0]["fold_length"] / used[0]["fold_length_lc"]
    for key in _GEOMETRY:
        v = np.array([f[key] for f in used], dtype=float)
        mean = float(v.mean()) if len(v) else None
        std = float(v.std(ddof=1)) if len(v) > 1 else (0.0 if len(v) == 1 else None)
        out[key] = mean
        out[key + "_std"] = std
        out[key + "_lc"] = None if mean is None else mean / l_c
        out[key + "_std_lc"] = None if std is None else std / l_c
    if used:
        c = np.array([f["contact_length"] for f in used], dtype=float)
        lines = sum(f["morphology"] == "line" for f in used)
        out["morphology"] = ("line" if lines * 2 > len(used) else "point" if lines * 2 < len(used)
                             else used[-1]["morphology"])
        out["morphology_counts"] = {"line": int(lines), "point": int(len(used) - lines)}
        out["contact_length"] = float(c.mean())
        out["contact_length_lc"] = float(c.mean()) / l_c
        sides = [f["side"] for f in used]
        out["alternating"] = bool(all(a == -b for a, b in zip(sides, sides[1:])))
    else:
        out.update(morphology=None, morphology_counts={"line": 0, "point": 0},
                   contact_length=None, contact_length_lc=None, alternating=None)
    return out


# ----------------------------------------------------------------------------- runs

def analyse_run(out_dir: Path | str | None = None, frames: Any = None,
                summary: dict | None = None, *, measure: str = "window", k: int = STEADY_K,
                tol: float = STEADY_TOL, **options: Any
                ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(folds, steady) of a run folder ``out_dir``, or of in-memory ``frames`` + ``summary``.

    ``options`` go to :class:`FoldTracker` (contact_height, line_contact, min_fold, x_feed).
    """
    from ..io import Trajectory

    if out_dir is not None:
        traj = Trajectory(out_dir)
        a0 = float(traj.attrs["spacing"])
        l_c = float(traj.attrs["gravitobending_length"])
        t_td, i_td = traj.touchdown_time, traj.touchdown_index
        seq = traj.frames()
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
    tracker = FoldTracker(a0, l_c, measure=measure, **options)
    for t, pos in seq:
        tracker.update(float(t), pos, t_td, i_td)
    return tracker.folds(), tracker.steady(k=k, tol=tol)


def summarise_run(out_dir: Path | str | None, frames: Any, summary: dict) -> dict[str, Any]:
    """The ``simulate(..., analyse=)`` hook: ``folds`` (extended) and ``steady`` for summary.json.

    Keeps the kernel's ``folds`` keys (touchdowns, touchdown_times, touchdown_particles) and
    adds ``list`` (one dict per fold, see :func:`detect_folds`), ``n_folds`` and the
    definitions used.  An analysis failure does not lose the run's summary: it is reported
    under ``folds["error"]`` and in ``warnings``.
    """
    base = dict((summary or {}).get("folds", {}))
    try:
        folds, steady = analyse_run(out_dir, frames, summary)
    except Exception as e:  # noqa: BLE001 - the run's summary must still be written
        msg = f"fold analysis failed: {type(e).__name__}: {e}"
        base.update(list=[], n_folds=0, error=msg)
        return {"folds": base,
                "steady": {"reached": False, "n_folds": 0, "steady_from_fold": None,
                           "morphology": None,
                           **{key + s: None for key in _GEOMETRY
                              for s in ("", "_lc", "_std", "_std_lc")}},
                "warnings": list((summary or {}).get("warnings", [])) + [msg]}
    base["list"] = folds
    base["n_folds"] = len(folds)
    base["definitions"] = DEFINITIONS
    return {"folds": base, "steady": steady}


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


# ----------------------------------------------------------------------------- figure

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
