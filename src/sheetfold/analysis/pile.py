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
    xq = x[:, None]
    cross = (xq >= lo) & (xq <= hi)
    below = cross & (_heights_at(xq, a, b) < y[:, None])
    top = np.where(below, _heights_at(xq, a, b) + distance, -np.inf).max(axis=1, initial=-np.inf)
    return np.maximum(out, top)


def _heights_at(xq: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(xq), len(a)): the height of each segment (a, b) on its line at x = xq (column);
    a vertical segment's higher end."""
    dx = b[:, 0] - a[:, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(dx != 0.0, (xq - a[:, 0]) / dx, 0.0)
    return np.where(dx != 0.0, a[:, 1] + f * (b[:, 1] - a[:, 1]), np.maximum(a[:, 1], b[:, 1]))


def layer_spacings(laid: np.ndarray, spacing: float, distance: float) -> dict[str, Any]:
    """How the laid sheet ``laid`` stacks: on a grid of spacing a0 over its x extent, the
    heights where its midline crosses each vertical line (a segment counts over [its left
    end, its right end), so a vertex is one crossing), sorted; of the gaps between
    successive crossings, those under 1.5 D are layers in contact.  ``max_layers`` (the
    most crossings on a line), ``contact_gaps`` (how many), their ``median_gap`` and
    quartiles ``q1_gap``, ``q3_gap`` [m] (None without contact; quartiles, not the
    extremes: where a layer turns back onto the one below, its two arms meet at the
    turn's vertex, and a line near it crosses them less than D apart)."""
    laid = np.asarray(laid, dtype=float)
    a, b = _segments(laid)
    if len(a) == 0:
        return {"max_layers": 0, "contact_gaps": 0, "median_gap": None, "q1_gap": None,
                "q3_gap": None}
    lo, hi = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
    grid = np.arange(lo.min(), hi.max(), spacing)[:, None]
    y = np.where((grid >= lo) & (grid < hi), _heights_at(grid, a, b), np.nan)
    y = np.sort(y, axis=1)  # NaN last
    gaps = np.diff(y, axis=1)
    contact = gaps[np.isfinite(gaps) & (gaps < 1.5 * distance)]
    q = np.quantile(contact, [0.25, 0.5, 0.75]) if len(contact) else [None] * 3
    return {"max_layers": int(np.isfinite(y).sum(axis=1).max()), "contact_gaps": len(contact),
            **{k: None if v is None else float(v)
               for k, v in zip(("q1_gap", "median_gap", "q3_gap"), q)}}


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
