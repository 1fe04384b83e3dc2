"""The geometry of one fold (side, l_f, w_f, h_f, contact length, morphology) and the folds
of one configuration."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .thresholds import CONTACT_HEIGHT_LC, LINE_CONTACT_LC
from .touchdowns import clean_touchdowns, contact_regions


def fold_geometry(positions: np.ndarray, first: int, last: int, spacing: float, l_c: float, *,
                  x_feed: float = 0.0, footprints: tuple[float, float] | None = None,
                  ground: float | np.ndarray = 0.0, contact_height: float | None = None,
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

    ``ground`` is the height of the surface the fold lies on: y = 0 by default, or one
    height per particle ``first..last`` (the pile under each, :func:`.pile.surface_under`);
    heights and the contact are then measured from it, and ``pile_height`` (the top of the
    surface under the fold) and ``fold_top`` (max y) are added.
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
    if np.ndim(ground):
        g["pile_height"] = float(np.max(ground))
        g["fold_top"] = float(seg[:, 1].max())
    for key in _LENGTHS + (("pile_height", "fold_top") if np.ndim(ground) else ()):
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
    idx, _ = clean_touchdowns(np.asarray(touchdowns, dtype=np.int64),
                               np.zeros(len(touchdowns)), spacing, l_c, min_fold)
    bounds = [0] + [int(i) for i in idx if i < len(pos)]
    folds = []
    for j in range(len(bounds) - 1):
        g = fold_geometry(pos, bounds[j], bounds[j + 1], spacing, l_c, x_feed=x_feed,
                          contact_height=contact_height, line_contact=line_contact)
        folds.append({"index": j, **g})
    return folds
