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
from numba import njit

from . import state as st
from .forces import compose
from .forces.compose import hinge_energy, segment_energy
from .model import Model, Setup, build
from .analysis.folds import TOUCH_GAP_LC
from .forces import bending, self_contact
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


def initial_state(problem: Problem, start_shape: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[st.State, np.record, Model]:
    """The start-up configuration, the integrators' constants and the model of a fed-sheet run.

    ``start_shape``: (positions, velocities), each (n, 2), bottom particle first, to start
    from instead of the hanging sheet (e.g. a flowing stationary shape: validation/
    belt_steady.py); see :func:`check_start_shape` for what it must satisfy.
    """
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
    motion = motion_constants(problem)
    carried = motion["carriage_speed"] + motion["carriage_amplitude"] * motion["carriage_omega"]
    if carried and not feed_speed_ramp_time(problem):
        vel[:, 0] = carried  # an unramped start: the sheet hangs from the moving carriage
    if start_shape is not None:
        pos, vel = check_start_shape(problem, *start_shape)
        n, y = len(pos), pos[:, 1]
    flags = np.zeros(n, dtype=np.uint8)
    flags[n - held:] = st.HELD_X | st.HELD_Y | st.FED
    fed_total = (problem.run.fed_length if problem.run.fed_length is not None
                 else feed.speed * problem.run.duration)
    # room for the whole run: 10% extra covers segments compressed below a0
    capacity = n + int(1.1 * fed_total / a0) + 16
    model = build_model(problem)
    state = st.State.allocate(pos, vel, flags, capacity, ledger_size=len(model.ledger),
                              history_rows=model.history_rows)
    sleep_speed = sleep_margin = sleep_every = sleep_reach = 0.0
    # a viscoelastic sheet keeps relaxing at rest: sleeping is off for it (the run says so)
    if num.sleeping and not model.history_rows:
        sleep_speed = num.sleep_speed_ratio * feed.speed
        sleep_margin = max(2, round(num.sleep_margin_lc * d.gravitobending_length / a0))
        # re-placed ten times per inserted particle: the resting sheet changes on that scale
        sleep_every = max(1, int(a0 / (10.0 * feed.speed) / problem.dt))
        if problem.sheet.self_contact:  # layers touch across: keep them apart from the frozen
            sleep_reach = sleep_reach_of(problem, sleep_every * problem.dt)
    constants = st.Constants(
        a0=a0, mass=model.mass, dt=problem.dt, lam=problem.step_damping, feeding=1.0,
        feed_x=0.0, feed_y=float(y[-1]), v0=feed.speed, ramp_time=feed_speed_ramp_time(problem),
        insert_matched=1.0 if opts.insertion == "matched" else 0.0, feed_held=float(held),
        # a touchdown starts a new contact region at least TOUCH_GAP_LC of sheet beyond the last
        touch_gap=float(max(2, int(TOUCH_GAP_LC * d.gravitobending_length / a0))),
        sleep_speed=sleep_speed, sleep_margin=float(sleep_margin), sleep_every=float(sleep_every),
        sleep_reach=sleep_reach,
        **motion)
    return state, constants, model


def check_start_shape(problem: Problem, pos: np.ndarray, vel: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """A start shape as float arrays, or ValueError saying what is wrong with it: (n, 2)
    positions and velocities, bottom particle first, segments of a0 (to 1e-4), the top
    ``held_count`` particles below the feed point (0, H) on the feed line, moving at V0
    along it, with a feed that runs at V0 from the start (no ramp, no carriage: the held
    particles would not match the feed's motion)."""
    pos, vel = np.array(pos, dtype=float), np.array(vel, dtype=float)
    a0, feed, held = problem.numerics.spacing, problem.feed, held_count(problem)
    if pos.ndim != 2 or pos.shape[1] != 2 or vel.shape != pos.shape or len(pos) < held + 2:
        raise ValueError(f"start shape: positions {pos.shape} and velocities {vel.shape} must "
                         f"both be (n, 2) with n >= {held + 2}")
    seg = np.hypot(*np.diff(pos, axis=0).T)
    if np.abs(seg / a0 - 1.0).max() > 1e-4:  # elastic strains (~1e-6) allowed
        raise ValueError(f"start shape: segment lengths {seg.min():.6g} to {seg.max():.6g} m, "
                         f"not the spacing a0 = {a0:.6g} m")
    if feed_speed_ramp_time(problem) or motion_constants(problem)["carriage_speed"] or \
            feed.carriage_amplitude or feed.angle:
        raise ValueError("start shape: needs a still, vertical feed at V0 from t = 0 "
                         "(numerics.ramp_length_lc = 0, no carriage, feed.angle = 0)")
    top = pos[len(pos) - held:]
    want = np.column_stack([np.zeros(held), feed.height - a0 * np.arange(held - 1, -1, -1)])
    if np.abs(top - want).max() > 1e-9 * feed.height or \
            np.abs(vel[len(pos) - held:] - [0.0, -feed.speed]).max() > 1e-9 * feed.speed:
        raise ValueError(f"start shape: the top {held} particles must hang from the feed point "
                         f"(0, H) a0 apart, moving at (0, -V0)")
    return pos, vel


def sleep_reach_of(problem: Problem, interval: float) -> float:
    """With self-contact, how near the awake sheet may be to the frozen one when the sleep
    boundary is placed (integrators/sleeping.py): the contact distance D plus the way a
    particle can move relative to the frozen sheet until the next placement, ``interval``
    [s] later.  Its speed is bounded by twice the free fall's from the feed, sqrt(V0^2 +
    2 g H) (a fold's whip stays below that: docs/ground.md, "Self-contact"), and never
    taken below 10 V0 (then the way is at most a0), plus the belt's and the carriage's."""
    feed, motion = problem.feed, motion_constants(problem)
    fall = math.sqrt(feed.speed**2 + 2.0 * problem.sheet.gravity * feed.height)
    speed = (max(10.0 * feed.speed, 2.0 * fall) + abs(motion["belt_speed"])
             + abs(motion["carriage_speed"])
             + motion["carriage_amplitude"] * motion["carriage_omega"])
    return self_contact.distance(problem.sheet) + speed * interval


def motion_constants(problem: Problem) -> dict[str, float]:
    """The integrators' constants of a moving ground and feed (:class:`state.Constants`)."""
    feed = problem.feed
    swing = feed.carriage_amplitude > 0.0
    return {"belt_speed": problem.ground.belt_speed, "feed_sin": math.sin(feed.angle),
            "feed_cos": math.cos(feed.angle), "carriage_speed": feed.carriage_speed,
            "carriage_amplitude": feed.carriage_amplitude,
            "carriage_omega": 2.0 * math.pi / feed.carriage_period if swing else 0.0}


def build_model(problem: Problem) -> Model:
    """The forces acting on the fed sheet: gravity, the sheet's own, the ground, air."""
    return build(Setup(problem.sheet, problem.numerics, problem.numerics.spacing,
                       air=problem.air, surface=problem.ground,
                       speed_scale=problem.feed.speed))


@njit(cache=True, error_model="numpy")
def feed_speed(t, v0, ramp_time):
    """Feed speed at time t: V0, or a smooth sin^2 rise over ramp_time (fed length V0 T/2)."""
    if t >= ramp_time:
        return v0
    s = math.sin(0.5 * math.pi * t / ramp_time)
    return v0 * s * s


@njit(cache=True, error_model="numpy", inline="always")
def _ramp(t, ramp_time):
    """The start-up ramp's factor at t (0 -> 1, sin^2) and its rate of change."""
    if t >= ramp_time:
        return 1.0, 0.0
    s = math.sin(0.5 * math.pi * t / ramp_time)
    return s * s, 0.5 * math.pi / ramp_time * math.sin(math.pi * t / ramp_time)


@njit(cache=True, error_model="numpy", inline="always")
def belt_velocity(c, t, dt):
    """The ground's velocity along x in the step at t: U, ramped with the feed."""
    return c.belt_speed * feed_speed(t + 0.5 * dt, 1.0, c.ramp_time)


@njit(cache=True, error_model="numpy", inline="always")
def feed_moves(c):
    """Whether the feed point moves or feeds off the vertical (else the paper's feed)."""
    return c.carriage_speed != 0.0 or c.carriage_amplitude != 0.0 or c.feed_sin != 0.0


@njit(cache=True, error_model="numpy")
def carriage(c, t):
    """The feed point's x offset and x velocity at t: ``U_c F(t) + A r(t) sin(omega t)``,
    r the start-up ramp and F its integral (both the carriage's drift and its swing start
    with the feed)."""
    r, r_dot = _ramp(t, c.ramp_time)
    ramp = c.ramp_time
    drift = t - 0.5 * ramp if t >= ramp else 0.5 * t - ramp * math.sin(math.pi * t / ramp) / (
        2.0 * math.pi)
    wt = c.carriage_omega * t
    x = c.carriage_speed * drift + c.carriage_amplitude * r * math.sin(wt)
    v = c.carriage_speed * r + c.carriage_amplitude * (r_dot * math.sin(wt)
                                                        + r * c.carriage_omega * math.cos(wt))
    return x, v


@njit(cache=True, error_model="numpy", inline="always")
def move_feed(s, c, t, dt):
    """Set the feed-held particles to the feed velocity for the step at t; returns the feed
    speed (along the feed direction; the carriage's velocity comes on top).

    The feed's work to change their speed (the start-up ramp) goes to the ledger.
    """
    m = c.mass
    v_feed = feed_speed(t + 0.5 * dt, c.v0, c.ramp_time)
    n = s.counts[st.C_N]
    if not feed_moves(c):  # the paper's feed, in the expressions it always had (bit for bit)
        for i in range(n - int(c.feed_held), n):
            s.acc[st.A_W_BOUNDARY] += 0.5 * m * (v_feed * v_feed - s.vel[i, 0] ** 2
                                                 - s.vel[i, 1] ** 2)
            s.vel[i, 0] = 0.0
            s.vel[i, 1] = -v_feed
        return v_feed
    vx = carriage(c, t + 0.5 * dt)[1] + v_feed * c.feed_sin
    vy = -v_feed * c.feed_cos
    for i in range(n - int(c.feed_held), n):
        s.acc[st.A_W_BOUNDARY] += 0.5 * m * (vx * vx + vy * vy - s.vel[i, 0] ** 2
                                             - s.vel[i, 1] ** 2)
        s.vel[i, 0] = vx
        s.vel[i, 1] = vy
    return v_feed


@njit(cache=True, error_model="numpy", inline="always")
def _feed_travel(s, c, top, t):
    """How far the top particle has moved from the feed point along the feed direction,
    and the feed point's x (the paper's feed: straight down from (feed_x, feed_y))."""
    if not feed_moves(c):
        return c.feed_y - s.pos[top, 1], c.feed_x
    fx = c.feed_x + carriage(c, t)[0]
    return ((s.pos[top, 0] - fx) * c.feed_sin - (s.pos[top, 1] - c.feed_y) * c.feed_cos), fx


@njit(error_model="numpy")  # not cached: see step.kernel_for
def insert_if_due(s, c, forces):
    """Feeding (Sec. II C): add a particle at the feed point once the top one is far enough
    (along the feed direction, from where the carriage has the feed point now).

    Called at the end of a step (the clock already advanced).  The caller guarantees room
    for one more particle.
    """
    n = s.counts[st.C_N]
    top = n - 1
    held = int(c.feed_held)
    lowest = n - held  # lowest particle held by the feed
    travelled, feed_x = _feed_travel(s, c, top, s.acc[st.A_TIME])
    if c.insert_matched > 0.0 and lowest >= 1:
        # strain-matched: the new segment is as long as the first free one below the feed
        dx = s.pos[lowest, 0] - s.pos[lowest - 1, 0]
        dy = s.pos[lowest, 1] - s.pos[lowest - 1, 1]
        new_len = math.sqrt(dx * dx + dy * dy)
        if travelled < new_len:
            return
        nx = s.pos[top, 0]
        ny = s.pos[top, 1] + new_len
        if feed_moves(c):  # up the feed direction from the top particle
            nx = s.pos[top, 0] - new_len * c.feed_sin
            ny = s.pos[top, 1] + new_len * c.feed_cos
    else:
        if travelled < c.a0:
            return
        nx = feed_x
        ny = c.feed_y
        new_len = math.sqrt((nx - s.pos[top, 0]) ** 2 + (ny - s.pos[top, 1]) ** 2)
    s.pos[n, 0] = nx
    s.pos[n, 1] = ny
    s.vel[n, 0] = s.vel[top, 0]
    s.vel[n, 1] = s.vel[top, 1]
    s.flags[n] = st.HELD_X | st.HELD_Y | st.FED
    s.flags[lowest] = s.flags[lowest] & ~(st.HELD_X | st.HELD_Y | st.FED)
    s.counts[st.C_N] = n + 1
    s.counts[st.C_INSERTED] += 1
    # energy brought in: the particle's kinetic and potential energy in the particle forces
    # (their work on it, were it brought from the origin, is minus that), the new segment's
    # and the new hinge's at the old top particle
    m = c.mass
    e = 0.5 * m * (s.vel[n, 0] ** 2 + s.vel[n, 1] ** 2) + compose.particle_potential(
        forces, nx, ny)
    e += segment_energy(forces, new_len)
    if top >= 1:
        theta = bending.turning_angle(s.pos[top, 0] - s.pos[top - 1, 0],
                                      s.pos[top, 1] - s.pos[top - 1, 1],
                                      nx - s.pos[top, 0], ny - s.pos[top, 1])
        e += hinge_energy(forces, theta)
    s.acc[st.A_E_INSERTED] += e
