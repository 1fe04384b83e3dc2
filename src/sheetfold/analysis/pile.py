"""The pile: what a fold lands on when the layers stack (``[sheet] self_contact = true``).

With self-contact a falling part of the sheet lands on the ground *or* on the sheet already
laid (docs/fold_analysis.md, "The pile").  Read from the stored frames:

* **laid sheet**: particles ``0 .. top``, ``top`` the highest particle landed so far (the
  sheet is laid oldest-first from its free lower end);
* a particle **touches the pile** when its distance to a segment of the laid sheet is below
  ``D + contact_height`` (D the self-contact distance of two midlines; contact_height the
  ground's 0.01 l_c), as it **touches the ground** when ``y < contact_height``;
* the **surface** under a point (x, y) is ``max(0, y_laid + D)`` over the laid segments that
  cross the vertical line at x below y: where the midline of a layer resting there sits
  (the ground's is y = 0, a flat pile of N layers' is N D).

Plain numpy on arrays, so hand-built piles can be checked against their known heights.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def contact_distance(parameters: dict[str, Any] | None) -> float | None:
    """D [m] of a run's parameters (``summary["parameters"]`` or the trajectory's config),
    or None when self-contact is off (the paper's case: folds pass through the laid sheet,
    there is no pile)."""
    sheet = (parameters or {}).get("sheet", {})
    if not sheet.get("self_contact", False):
        return None
    d = sheet.get("self_contact_thickness")
    return float(sheet["thickness"] if d is None else d)


def distance_from_config(config_json: str | None) -> float | None:
    """:func:`contact_distance` of a trajectory's ``config`` attribute (JSON)."""
    return None if not config_json else contact_distance(json.loads(config_json))


def _segments(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ends (a, b), each (m, 2), of the segments of ``pos`` with finite ends (a belt leaves
    the rows it removed NaN)."""
    a, b = pos[:-1], pos[1:]
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    return a[ok], b[ok]


def segment_distances(points: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(len(points), len(pos) - 1): the distance of each point to each segment of ``pos``
    (inf for a segment with a NaN end)."""
    p = np.asarray(points, dtype=float)[:, None, :]
    a, b = pos[None, :-1, :], pos[None, 1:, :]
    e = b - a
    ee = np.einsum("...k,...k", e, e)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.einsum("...k,...k", p - a, e) / ee, 0.0, 1.0)
    r = p - (a + t[..., None] * e)
    d = np.sqrt(np.einsum("...k,...k", r, r))
    return np.where(np.isfinite(d), d, np.inf)


def surface_under(x: np.ndarray, y: np.ndarray, laid: np.ndarray, distance: float) -> np.ndarray:
    """The surface under each point (x_i, y_i): ``max(0, y_laid + D)`` over the segments of
    the laid sheet ``laid`` (k, 2) that cross x = x_i below y_i (0: the ground).  A vertical
    segment crosses where its x is; ``y = inf`` gives the top of the laid sheet at x."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    out = np.zeros(len(x))
    if len(laid) < 2 or len(x) == 0:
        return out
    a, b = _segments(np.asarray(laid, dtype=float))
    lo, hi = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
    dx = b[:, 0] - a[:, 0]
    xq = x[:, None]
    cross = (xq >= lo) & (xq <= hi)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(dx != 0.0, (xq - a[:, 0]) / dx, 0.0)
    y_seg = np.where(dx != 0.0, a[:, 1] + f * (b[:, 1] - a[:, 1]), np.maximum(a[:, 1], b[:, 1]))
    below = cross & (y_seg < y[:, None])
    top = np.where(below, y_seg + distance, -np.inf).max(axis=1, initial=-np.inf)
    return np.maximum(out, top)


def touching_pile(pos: np.ndarray, candidates: np.ndarray, top: int, gap: int, distance: float,
                  contact_height: float) -> np.ndarray:
    """Which of ``candidates`` (indices > top) lie within ``D + contact_height`` of a segment
    of the laid sheet ``0 .. top`` that ends more than ``gap`` particles below them (not the
    sheet they hang from)."""
    hit = np.zeros(len(candidates), dtype=bool)
    if top < 1 or len(candidates) == 0:
        return hit
    laid = pos[: top + 1]
    reach = distance + contact_height
    y_top = np.nanmax(laid[:, 1]) if np.isfinite(laid[:, 1]).any() else -np.inf
    near = np.flatnonzero(pos[candidates, 1] < y_top + reach)  # the rest is far above it
    if len(near) == 0:
        return hit
    idx = candidates[near]
    d = segment_distances(pos[idx], laid)
    # segment j (particles j, j+1) counts for particle i if j + 1 < i - gap
    own = np.arange(top)[None, :] + 1 >= (idx - gap)[:, None]
    d[own] = np.inf
    hit[near] = d.min(axis=1) < reach
    return hit


def pile_profile(laid: np.ndarray, spacing: float, distance: float) -> dict[str, Any]:
    """The upper surface of the laid sheet ``laid`` (its midline's top + D, on a grid of
    spacing a0 over its x extent): ``max_height``, ``mean_height`` [m], ``x_min``, ``x_max``."""
    laid = np.asarray(laid, dtype=float)
    xs = laid[np.isfinite(laid).all(axis=1), 0]
    if len(xs) < 2:
        return {"max_height": 0.0, "mean_height": 0.0, "x_min": None, "x_max": None}
    grid = np.arange(xs.min(), xs.max() + 0.5 * spacing, spacing)
    s = surface_under(grid, np.full(len(grid), np.inf), laid, distance)
    return {"max_height": float(s.max()), "mean_height": float(s.mean()),
            "x_min": float(xs.min()), "x_max": float(xs.max())}
