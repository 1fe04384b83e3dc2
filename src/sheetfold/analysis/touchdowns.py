"""Touchdowns: the first contact of a new contact region, read from stored frames or from
one configuration by the kernel's rule, and the clean-up of too-short folds."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from .pile import touching_pile
from .thresholds import CONTACT_HEIGHT_LC, MIN_FOLD_LC, TOUCH_GAP_LC


def gap_particles(spacing: float, l_c: float, gap: float | None) -> int:
    """The touchdown gap in particles: ``gap`` [m], at least 1; by default ``TOUCH_GAP_LC`` l_c,
    at least 2."""
    return max(2, int(TOUCH_GAP_LC * l_c / spacing)) if gap is None else max(1, int(gap / spacing))


class TouchdownDetector:
    """The kernel's touchdown rule applied frame by frame (see :func:`detect_touchdowns`).

    With ``pile`` (the self-contact distance D [m]) a particle also lands when it first
    comes within ``D + contact_height`` of the sheet already laid (:mod:`.pile`); ``log``
    then lists every touchdown as (time, particle, "ground" or "pile")."""

    def __init__(self, spacing: float, l_c: float, contact_height: float | None = None,
                 ground: float = 0.0, gap: float | None = None, pile: float | None = None):
        self.y_c = CONTACT_HEIGHT_LC * l_c if contact_height is None else contact_height
        self.gap = gap_particles(spacing, l_c, gap)
        self.ground = ground
        self.pile = pile
        self.landed = np.zeros(0, dtype=bool)
        self.top = 0
        self.log: list[tuple[float, int, str]] = []

    def update(self, t: float, pos: np.ndarray) -> list[tuple[float, int]]:
        pos = np.asarray(pos)
        if len(pos) > len(self.landed):
            self.landed = np.concatenate(
                [self.landed, np.zeros(len(pos) - len(self.landed), dtype=bool)])
        on_ground = (pos[:, 1] - self.ground < self.y_c) & ~self.landed[: len(pos)]
        on_pile = np.zeros(0, dtype=np.int64)
        if self.pile is not None:  # the hanging sheet's first contacts with the laid one
            rest = np.arange(self.top + 1, len(pos))
            rest = rest[~on_ground[rest]]
            on_pile = rest[touching_pile(pos, rest, self.top, self.gap, self.pile, self.y_c)]
            on_ground[on_pile] = True
        new = np.flatnonzero(on_ground)
        out = []
        for i in new:
            if i > self.top + self.gap:
                out.append((float(t), int(i)))
                self.log.append((float(t), int(i), "pile" if i in on_pile else "ground"))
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
    det = TouchdownDetector(spacing, l_c, contact_height, ground, gap)
    found = [td for t, pos in zip(times, positions_list) for td in det.update(t, pos)]
    return (np.array([t for t, _ in found], dtype=float),
            np.array([i for _, i in found], dtype=np.int64))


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
    g = gap_particles(spacing, l_c, gap)
    on = np.flatnonzero(pos[:, 1] - ground < y_c)
    out = []
    top = 0
    for i in on:
        if i > top + g:
            out.append(int(i))
        top = max(top, int(i))
    return np.array(out, dtype=np.int64)


def clean_touchdowns(index: np.ndarray, times: np.ndarray, spacing: float, l_c: float,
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
