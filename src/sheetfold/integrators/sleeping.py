"""Sleeping: the sheet of finished folds is frozen behind a stretch stuck on the ground.

The fed sheet is laid oldest-first: particle 0 landed first, the feed holds the last
ones.  Particles ``0 .. a-1`` (``a = counts[C_ASLEEP]``) are asleep: the integrators do
not move them and skip their elements, so a long run costs what its active part costs.
Particle ``a - 1`` acts on the first awake one as a fixed end.

Why this leaves the awake sheet's motion unchanged: a particle's force depends on its
neighbours up to two away (bending elements span three particles).  If particles
``a-2, a-1`` lie stuck on the ground (static friction holds them, their velocity is zero
to round-off), the awake sheet sees the same fixed end whether the sheet behind them is
integrated or not.  So the boundary is placed inside a *run* of ``margin`` particles at
rest in contact with the ground (speed below ``sleep_speed``), with two of them asleep
and the rest awake as the buffer that detects a disturbance.  Only folds whose
measurement is over are frozen: the run must lie below the touchdown before last (the
fold analysis samples a fold until the touchdown after the one that closes it).

The sheet behind such a run need not be at rest: without air drag the old loops standing
on the ground ring for a long time (their Kelvin-Voigt damping ratio is ~1e-5), which
cannot reach the awake sheet through the stuck run.  Freezing stops that ringing; its
kinetic energy goes to the ledger as ``dissipated_sleeping``, and the stored energy of
the frozen sheet stays in the budget unchanged.

The boundary is re-placed every ``sleep_every`` steps.  If a buffer particle moves (the
run was pushed), the sheet wakes down to the next stuck run below.

With self-contact the awake sheet also touches the frozen one *across* (a layer landing on
the sheet laid before it), which the two-neighbour argument does not cover.  So there the
frozen sheet is also kept out of the awake sheet's reach, ``sleep_reach`` = D plus the way
a particle moves between two placements at a bound of its speed
(:func:`sheetfold.feeding.sleep_reach_of`; D + a0 in the paper's dynamic case): no awake
particle beyond the buffer comes within it of a segment with a frozen end, judged on a
height map of the frozen sheet along x (:func:`_lowest_reached`, conservative: it may keep
a little more awake, never less).  A particle resting on laid sheet is not stuck: the
layers' friction is regularised (below mu f_n / c_t they creep, and with the default
``self_friction = 0`` nothing holds them), so a run is only ever stuck on the ground
(y < 0), and the sheet under a resting layer stays awake with it.  The awake sheet then
sees the frozen one only through the fixed end again, and its contact forces are those of
the run without sleeping (every particle, asleep or not, stays an obstacle of the pair
contact all the same: forces/self_contact.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..state import (A_D_SLEEPING, C_ASLEEP, C_N, C_REMOVED, C_STEPS, C_TOUCHDOWNS, HELD_X,
                     HELD_Y)

#: particles of the run that are asleep (the fixed end and the one behind it)
_ASLEEP_IN_RUN = 2


@njit(cache=True, error_model="numpy", inline="always")
def after_step(s, c, u=0.0):
    """Called by the integrators after each step: re-places the boundary when it is due.
    (The kernels read the boundary, ``counts[C_ASLEEP]``, at the start of a step.)
    ``u``: the ground's velocity along x (a belt), against which rest is judged."""
    if c.sleep_speed > 0.0 and s.counts[C_STEPS] % int(c.sleep_every) == 0:
        update(s, c, u)


@njit(cache=True, error_model="numpy", inline="always")
def _stuck(s, i, v2, u):
    """Particle i lies on the ground at rest relative to it (and is not held)."""
    if s.flags[i] & (HELD_X | HELD_Y) or s.pos[i, 1] >= 0.0:
        return False
    vx = s.vel[i, 0] - u
    return vx * vx + s.vel[i, 1] * s.vel[i, 1] <= v2


@njit(cache=True, error_model="numpy")
def _run_below(s, top, bottom, run, v2, u):
    """Start of the highest run of ``run`` stuck particles within ``bottom .. top``; -1 if
    there is none."""
    length = 0
    for i in range(top, bottom - 1, -1):
        if _stuck(s, i, v2, u):
            length += 1
            if length == run:
                return i
        else:
            length = 0
    return -1


@njit(cache=True, error_model="numpy")
def _lowest_reached(s, a, reach, skip):
    """The lowest of the frozen particles ``0 .. a-1`` that an awake particle ``a + skip ..``
    may be within ``reach`` of (as a particle or a segment's end, either way round); ``a``
    if none.  Judged on the frozen sheet's height map along x, in cells ``reach`` wide
    (particle ``a``, the fixed end's partner, counts for the heights): an awake particle
    is near the frozen sheet of the cells within ``reach`` + the longest segment's x
    extent of it if it lies below their highest particle + ``reach``."""
    n = s.counts[C_N]
    if reach <= 0.0 or a <= 0 or a + skip >= n:
        return a
    pos = s.pos
    x_min, x_max, seg = pos[0, 0], pos[0, 0], 0.0
    for i in range(1, n):
        seg = max(seg, abs(pos[i, 0] - pos[i - 1, 0]))
        if i <= a:
            x_min, x_max = min(x_min, pos[i, 0]), max(x_max, pos[i, 0])
    cells = int((x_max - x_min) / reach) + 1
    top = np.full(cells, -np.inf)
    low = np.full(cells, a, np.int64)
    for i in range(a + 1):
        k = int((pos[i, 0] - x_min) / reach)
        top[k] = max(top[k], pos[i, 1])
        if i < a:
            low[k] = min(low[k], i)
    lowest = a
    for p in range(a + skip, n):
        k0 = max(int(np.floor((pos[p, 0] - reach - seg - x_min) / reach)), 0)
        k1 = min(int(np.floor((pos[p, 0] + reach + seg - x_min) / reach)), cells - 1)
        for k in range(k0, k1 + 1):
            if pos[p, 1] < top[k] + reach:
                lowest = min(lowest, low[k])
    return lowest


@njit(cache=True, error_model="numpy")
def _boundary_below(s, top, bottom, run, v2, u, reach):
    """The highest sleep boundary (first awake particle) in a run of ``run`` stuck
    particles within ``bottom .. top`` whose frozen sheet no awake particle beyond the
    buffer can reach (:func:`_lowest_reached`); -1 if there is none."""
    while True:
        start = _run_below(s, top, bottom, run, v2, u)
        if start < 0:
            return -1
        a = start + _ASLEEP_IN_RUN
        lowest = _lowest_reached(s, a, reach, run - _ASLEEP_IN_RUN)
        if lowest >= a:
            return a
        # the run's frozen part must lie below the lowest particle reached
        top = min(top, lowest - _ASLEEP_IN_RUN + run - 1, start + run - 2)


@njit(cache=True, error_model="numpy")
def update(s, c, u=0.0):
    """Re-place the sleep boundary now (rest judged relative to the ground, moving at u
    along x); returns the first awake particle.  The asleep sheet moves with the ground
    (the integrators carry it, :func:`sheetfold.integrators.step.finish_step`)."""
    n = s.counts[C_N]
    a = s.counts[C_ASLEEP]
    run = max(int(c.sleep_margin), _ASLEEP_IN_RUN + 3)
    v2 = c.sleep_speed * c.sleep_speed
    if a > 0:
        woken = _lowest_reached(s, a, c.sleep_reach, run - _ASLEEP_IN_RUN) < a
        for i in range(a, min(a + run - _ASLEEP_IN_RUN, n)):
            woken = woken or not _stuck(s, i, v2, u)
        if woken:  # the buffer moved or a layer came near: wake to the next run below
            a = max(_boundary_below(s, a - 1, 0, run, v2, u, c.sleep_reach), 0)
            s.counts[C_ASLEEP] = a
            return a
    k = min(s.counts[C_TOUCHDOWNS], s.events.shape[0])
    if k < 2:
        return a
    # the last particle of the folds measured (the log's indices are global)
    behind = int(s.events[k - 2, 1]) - s.counts[C_REMOVED] - 1
    new = _boundary_below(s, behind, a, run, v2, u, c.sleep_reach)
    if new > a:
        half_m = 0.5 * c.mass
        for i in range(a, new):
            # the kinetic energy lost in stopping it on the ground (moving at u)
            s.acc[A_D_SLEEPING] += half_m * (s.vel[i, 0] ** 2 + s.vel[i, 1] ** 2 - u * u)
            s.vel[i, 0] = u
            s.vel[i, 1] = 0.0
        s.counts[C_ASLEEP] = new
        a = new
    return a
