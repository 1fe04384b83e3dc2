"""Where the sheet comes from: the feed point, the start-up and the feeding boundary condition.

The feed point is (0, H); the ground is y = 0.  Particle 0 is the free lower end, the last
particle is at the feed.  The feed holds the top particle (``pinned``) or the top two
(``clamped``: vertical tangent) moving down at the feed speed; once the top particle has
travelled one segment below the feed point a new particle is added there (Sec. II C), and
the lowest held particle is released.  Landed particles stay in the system.

Start-ups (``start``):

* ``paper``: a straight unstressed sheet of length H, every particle moving at V0, its
  lower end touching the ground at t = 0.
* ``ramp``: the sheet hanging at rest in its equilibrium (stretched by its own weight),
  lower end resting on the ground; the feed speed rises smoothly to V0 while
  ``ramp_length_lc`` l_c is fed.  Avoids the violent collapse of the paper's start.

Both carry the symmetry-breaking ``perturbation``: the sheet's angle from the vertical is
``phi(s) = perturbation cos(pi s / 2L)`` (s from the lower end, L up to the held part),
so it is vertical at the feed and meets the ground at the angle ``perturbation`` [rad];
a positive value puts the lower end at x > 0, and the first fold falls on that side.  Segment lengths are unchanged by the bend, so the start stays unstressed
(paper) or in hanging equilibrium (ramp).
"""

from __future__ import annotations

import math

import numpy as np

from . import state as st
from .chain import pack_params
from .params import Problem


def feed_speed_ramp_time(problem: Problem) -> float:
    opts = problem.numerics.options
    if opts.start != "ramp" or opts.ramp_length_lc == 0:
        return 0.0
    # fed length during a sin^2 rise of duration T is V0 T / 2
    return 2.0 * opts.ramp_length_lc * problem.derived.gravitobending_length / problem.feed.speed


def fed_length_at(problem: Problem, t: float) -> float:
    """Sheet fed by time ``t``: ``V0 (t/2 - T sin(pi t/T)/(2 pi))`` during the sin^2 rise of
    the feed speed (duration T, :func:`feed_speed_ramp_time`), ``V0 (t - T/2)`` after it."""
    v0 = problem.feed.speed
    ramp = feed_speed_ramp_time(problem)
    if ramp == 0 or t >= ramp:
        return v0 * (t - ramp / 2) if ramp else v0 * t
    return v0 * (t / 2 - ramp * math.sin(math.pi * t / ramp) / (2 * math.pi))


def duration_for_fed_length(problem: Problem, fed_length: float) -> float:
    """Simulated time needed to feed ``fed_length`` (accounts for the start-up ramp)."""
    ramp = feed_speed_ramp_time(problem)
    ramp_fed = 0.5 * problem.feed.speed * ramp
    if fed_length <= ramp_fed:
        # invert fed_length_at numerically
        lo, hi = 0.0, ramp
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fed_length_at(problem, mid) < fed_length else (lo, mid)
        return hi
    return ramp + (fed_length - ramp_fed) / problem.feed.speed


def held_count(problem: Problem) -> int:
    return 2 if problem.numerics.options.feed_boundary == "clamped" else 1


def initial_state(problem: Problem) -> tuple[st.State, np.ndarray]:
    """The start-up configuration and the kernel parameters of a fed-sheet run."""
    sheet, feed, num = problem.sheet, problem.feed, problem.numerics
    a0 = num.spacing
    d = problem.derived
    n = int(round(feed.height / a0)) + 1
    opts = num.options
    if opts.start == "ramp":
        # hanging equilibrium: segment j carries the weight of particles 0..j
        tension = (np.arange(n - 1) + 1.0) * d.particle_mass * sheet.gravity
        seg_len = a0 * (1.0 + tension / (d.axial_stiffness * a0))
        velocity = 0.0
    else:
        seg_len = np.full(n - 1, a0)
        velocity = -feed.speed
    # tangent angle from the vertical: the perturbation at the ground, zero at the feed;
    # built segment by segment so the lengths (and so the tensions) are exactly as above
    held = held_count(problem)
    s_mid = np.minimum((np.arange(n - 1) + 0.5) / (n - held), 1.0)  # held part: vertical
    phi = opts.perturbation * np.cos(0.5 * math.pi * s_mid)
    steps = seg_len[:, None] * np.column_stack([-np.sin(phi), np.cos(phi)])
    pos = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    pos[:, 0] -= pos[-1, 0]
    y = pos[:, 1]
    vel = np.zeros_like(pos)
    vel[:, 1] = velocity
    flags = np.zeros(n, dtype=np.uint8)
    flags[n - held:] = st.HELD_X | st.HELD_Y | st.FED
    fed_total = (problem.run.fed_length if problem.run.fed_length is not None
                 else feed.speed * problem.run.duration)
    # room for the whole run: 10% extra covers segments compressed below a0
    capacity = n + int(1.1 * fed_total / a0) + 16
    state = st.State.allocate(pos, vel, flags, capacity)
    p = pack_params(sheet, num, a0, problem.dt, problem.step_damping, ground=True, gravity=True)
    p[st.P_FEED] = 1.0
    p[st.P_FEED_X] = 0.0
    p[st.P_FEED_Y] = y[-1]
    p[st.P_V0] = feed.speed
    p[st.P_RAMP_TIME] = feed_speed_ramp_time(problem)
    p[st.P_INSERT_MATCHED] = 1.0 if opts.insertion == "matched" else 0.0
    p[st.P_FEED_HELD] = held
    # a touchdown starts a new contact region at least l_c / 4 of sheet beyond the last one
    p[st.P_TOUCH_GAP] = max(2, int(0.25 * d.gravitobending_length / a0))
    if num.sleeping:
        p[st.P_SLEEP_SPEED] = num.sleep_speed_ratio * feed.speed
        p[st.P_SLEEP_MARGIN] = max(2, round(num.sleep_margin_lc * d.gravitobending_length / a0))
        # re-placed ten times per inserted particle: the resting sheet changes on that scale
        p[st.P_SLEEP_EVERY] = max(1, int(a0 / (10.0 * feed.speed) / problem.dt))
    return state, p
