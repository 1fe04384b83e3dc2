"""The first fold on a quasistatic path: touchdowns, Fig. 2's curves 1-6, w_f and h_f.

A **touchdown** is a landing more than ``TOUCH_GAP_LC`` l_c of sheet beyond every particle
landed so far (the dynamic kernel's rule, :mod:`..analysis.touchdowns`); the first one
closes the first fold (particles 0 .. i_close), as in the fold analysis.  Curves: 1 the
first configuration with |x| > 0.1 l_c; 2 the first with 0.3 l_c of sheet lying on the
ground from the free end; 3 the widest before the closing touchdown; 5 the closing
touchdown (the sheet meets the ground, i.e. the lower layer at zero thickness); 4 midway
in fed length between 3 and 5; 6 the last configuration (the loop settled: with stuck
landed sheet it no longer changes once the sheet beyond the closing particle lies down).

Widths of the loop: the fold analysis' ones (:func:`..analysis.geometry.fold_geometry`,
footprints = where particles 0 and i_close landed) and ``width_from_feed``, far end to the
feed plane x = 0.  At curve 6 the free end lies at the feed plane and the sheet laid after
the closing touchdown runs back to it, so the fold begins and ends at the feed plane and
``width_from_feed`` is the paper's (and Mahadevan & Keller's) w_f (docs/quasistatic.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..analysis.geometry import fold_geometry
from ..analysis.thresholds import MIN_FOLD_LC, TOUCH_GAP_LC
from .path import Frames

#: the keys of fold_geometry kept per curve
GEOMETRY_KEYS = ("fold_length_lc", "fold_width_lc", "fold_height_lc", "loop_width_lc",
                 "width_from_feed_lc", "span_lc", "contact_length_lc", "morphology", "side")


def touchdowns(landings: list[tuple[float, int, float]], a0: float, l_c: float
               ) -> list[tuple[float, int, float]]:
    """The landings (fed length, particle, x) that are touchdowns."""
    gap = max(2, int(TOUCH_GAP_LC * l_c / a0))
    shortest = MIN_FOLD_LC * l_c / a0
    out: list[tuple[float, int, float]] = []
    reach, start = -1, 0
    for fed, i, x in landings:
        if reach >= 0 and i > reach + gap and i - start >= shortest:
            out.append((fed, i, x))
            start = i
        reach = max(reach, i)
    return out


def _first(cond: list[bool]) -> int | None:
    return next((k for k, c in enumerate(cond) if c), None)


def curves(frames: Frames, close_fed: float | None, a0: float, l_c: float) -> dict[str, int]:
    """The frame index of each of Fig. 2's curves that the path reached."""
    n = len(frames.fed)
    before = [f <= (close_fed if close_fed is not None else np.inf) + 1e-9 * a0
              for f in frames.fed]
    spread = [float(np.abs(p[:, 0]).max()) for p in frames.pos]
    laid = []
    for on in frames.landed:
        run = int(np.argmax(~on)) if not on.all() else len(on)
        laid.append((run - 1) * a0 >= 0.3 * l_c)
    out: dict[str, int] = {}
    for name, k in (("1", _first([s > 0.1 * l_c for s in spread])), ("2", _first(laid))):
        if k is not None:
            out[name] = k
    k_before = [k for k in range(n) if before[k]]
    if k_before:
        out["3"] = max(k_before, key=lambda k: spread[k])
    if close_fed is not None:
        k5 = _first([f >= close_fed - 1e-9 * a0 for f in frames.fed])
        out["5"] = k5
        mid = 0.5 * (frames.fed[out.get("3", 0)] + close_fed)
        out["4"] = int(np.argmin(np.abs(np.array(frames.fed) - mid)))
        out["6"] = n - 1
    return out


def first_fold(frames: Frames, landings: list[tuple[float, int, float]], a0: float,
               l_c: float) -> dict[str, Any]:
    """The first fold: its touchdown, curves and geometry at curves 5 and 6."""
    tds = touchdowns(landings, a0, l_c)
    close = tds[0] if tds else None
    marks = curves(frames, close[0] if close else None, a0, l_c)
    out: dict[str, Any] = {
        "closed": close is not None,
        "curves": {c: {"frame": k, "fed_length_lc": frames.fed[k] / l_c,
                       "spread_lc": float(np.abs(frames.pos[k][:, 0]).max()) / l_c}
                   for c, k in sorted(marks.items())},
        "touchdowns": [{"fed_length_lc": f / l_c, "particle": i, "x_lc": x / l_c}
                       for f, i, x in tds],
    }
    if close is None:
        return out
    fp = (landings[0][2], close[2])
    for c in ("5", "6"):
        g = fold_geometry(frames.pos[marks[c]], 0, close[1], a0, l_c, footprints=fp)
        out[f"curve{c}"] = {k: g[k] for k in GEOMETRY_KEYS}
    out["closing_particle"] = close[1]
    out["fed_at_close_lc"] = close[0] / l_c
    out["footprints_lc"] = [fp[0] / l_c, fp[1] / l_c]
    return out
