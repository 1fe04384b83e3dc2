"""The paper's integrator: semi-implicit (symplectic) Euler with numerical damping (Eqs. 8-9).

    v^{t+dt} = v^t (1 - lambda) + a^t dt,     r^{t+dt} = r^t + v^{t+dt} dt

First order, symplectic for lambda = 0 (energy error bounded, O(dt)), conditionally stable:
``K dt^2 + 2 C dt <= 4 m`` on the stiffest mode (see :func:`sheetfold.params.stability_limit`).

The whole time loop, feeding included, runs compiled; Python is only visited between
output frames.  Energy ledger per step (v_bar = (v_old + v_new) / 2):

* axial and bending dampers: their Rayleigh power at v_old, times dt;
* contact dashpot and friction: ``-f v_bar dt``;  numerical damping: ``lambda m v_old . v_bar``;
* held components: the constraint force R = m (v_new - v_old)/dt - F does work ``R v_bar dt``;
* inserted particles bring their kinetic, gravitational and elastic energy.

With these, kinetic energy changes exactly by the work of all forces over the step, so the
budget closes up to the O(dt) error of the conservative forces.

Speed: a step is three loops, over segments, bending elements and particles (the update,
which also sums each segment's tension and shear into its resultant).  Each is free of
branches and of dependences between iterations, so the compiler vectorises it; the
ledger sums are vectorised reductions (partial sums: the ledger's round-off differs from
a sequential sum's, the motion does not).  Touchdowns are logged by a scalar loop of
their own, run only in the steps after a move that left a not yet landed particle below
the ground.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from ..forces import axial, bending, contact
from ..params import DT_SAFETY, Derived
from . import sleeping
from ..state import (A_D_AXIAL, A_D_BENDING, A_D_CONTACT, A_D_FRICTION, A_D_NUMERICAL,
                     A_E_INSERTED, A_FED, A_MAX_ANGLE, A_TIME, A_W_BOUNDARY,
                     C_ASLEEP, C_INSERTED, C_N, C_STEPS, C_TOP_LANDED, C_TOUCHDOWNS, FED, FULL, HELD_X,
                     HELD_Y, LANDED, OK, P_A0, P_BENDING_PAPER, P_CA, P_CB, P_CN, P_DT, P_FEED,
                     P_FEED_HELD, P_FEED_X, P_FEED_Y, P_FRICTION_MODEL, P_G, P_GROUND, P_GX,
                     P_INSERT_MATCHED, P_KA, P_KB, P_KC, P_LAMBDA, P_MASS, P_MU_F, P_RAMP_TIME,
                     P_SLEEP_SPEED, P_TOUCH_GAP, P_V0)


@njit(cache=True, error_model="numpy")
def feed_speed(t, v0, ramp_time):
    """Feed speed at time t: V0, or a smooth sin^2 rise over ramp_time (fed length V0 T/2)."""
    if t >= ramp_time:
        return v0
    s = math.sin(0.5 * math.pi * t / ramp_time)
    return v0 * s * s


@njit(cache=True, error_model="numpy", inline="always")
def move_feed(s, p, t, dt):
    """Set the feed-held particles to the feed velocity for the step at t; returns it.

    The feed's work to change their speed (the start-up ramp) goes to the ledger.
    """
    m = p[P_MASS]
    v_feed = feed_speed(t + 0.5 * dt, p[P_V0], p[P_RAMP_TIME])
    n = s.counts[C_N]
    for i in range(n - int(p[P_FEED_HELD]), n):
        s.acc[A_W_BOUNDARY] += 0.5 * m * (v_feed * v_feed - s.vel[i, 0] ** 2 - s.vel[i, 1] ** 2)
        s.vel[i, 0] = 0.0
        s.vel[i, 1] = -v_feed
    return v_feed


@njit(cache=True, error_model="numpy")
def _insert_if_due(s, p):
    """Feeding (Sec. II C): add a particle at the feed point once the top one is far enough.

    The caller guarantees room for one more particle.
    """
    n = s.counts[C_N]
    top = n - 1
    held = int(p[P_FEED_HELD])
    lowest = n - held  # lowest particle held by the feed
    travelled = p[P_FEED_Y] - s.pos[top, 1]
    if p[P_INSERT_MATCHED] > 0.0 and lowest >= 1:
        # strain-matched: the new segment is as long as the first free one below the feed
        dx = s.pos[lowest, 0] - s.pos[lowest - 1, 0]
        dy = s.pos[lowest, 1] - s.pos[lowest - 1, 1]
        new_len = math.sqrt(dx * dx + dy * dy)
        if travelled < new_len:
            return
        nx = s.pos[top, 0]
        ny = s.pos[top, 1] + new_len
    else:
        if travelled < p[P_A0]:
            return
        nx = p[P_FEED_X]
        ny = p[P_FEED_Y]
        new_len = math.sqrt((nx - s.pos[top, 0]) ** 2 + (ny - s.pos[top, 1]) ** 2)
    s.pos[n, 0] = nx
    s.pos[n, 1] = ny
    s.vel[n, 0] = s.vel[top, 0]
    s.vel[n, 1] = s.vel[top, 1]
    s.flags[n] = HELD_X | HELD_Y | FED
    s.flags[lowest] = s.flags[lowest] & ~(HELD_X | HELD_Y | FED)
    s.counts[C_N] = n + 1
    s.counts[C_INSERTED] += 1
    # energy brought in: the particle's kinetic and gravitational energy, the new segment's
    # stretch and the new bending angle at the old top particle.
    m = p[P_MASS]
    stretch = new_len - p[P_A0]
    e = 0.5 * m * (s.vel[n, 0] ** 2 + s.vel[n, 1] ** 2) + m * (p[P_G] * ny - p[P_GX] * nx)
    e += 0.5 * p[P_KA] * stretch * stretch
    if top >= 1:
        theta = bending.turning_angle(s.pos[top, 0] - s.pos[top - 1, 0],
                                      s.pos[top, 1] - s.pos[top - 1, 1],
                                      nx - s.pos[top, 0], ny - s.pos[top, 1])
        e += 0.5 * p[P_KB] * theta * theta / p[P_A0]
    s.acc[A_E_INSERTED] += e


@intrinsic
def _plus(typingctx, total, x):
    """``total + x`` for a loop's ledger sum, free to be reassociated.

    The flag sits on this one addition only (numba's fastmath would put it on the whole
    kernel): the compiler may vectorise the loop, summing in several partial sums (a
    round-off change to the ledger), while the physics keeps its order of operations.
    """
    def codegen(context, builder, sig, args):
        return builder.fadd(args[0], args[1], flags=("reassoc", "nsz"))
    return types.float64(types.float64, types.float64), codegen


@intrinsic
def _larger(typingctx, a, b):
    """``max(a, b)`` for a loop's running maximum, as a reduction the compiler vectorises
    (the no-NaN flag: a NaN angle, of a sheet that blew up, need not propagate)."""
    def codegen(context, builder, sig, args):
        flags = ("nnan", "nsz")
        above = builder.fcmp_ordered(">", args[0], args[1], flags=flags)
        return builder.select(above, args[0], args[1], flags=flags)
    return types.float64(types.float64, types.float64), codegen


@njit(cache=True, error_model="numpy", inline="always")
def book(s, d_axial, d_bend, max_angle, d_num, d_fric, d_cont, w_bound):
    """Add a step's ledger increments (J) and its largest bending angle to ``s.acc``
    (every method)."""
    s.acc[A_D_AXIAL] += d_axial
    s.acc[A_D_BENDING] += d_bend
    if max_angle > s.acc[A_MAX_ANGLE]:
        s.acc[A_MAX_ANGLE] = max_angle
    s.acc[A_D_NUMERICAL] += d_num
    s.acc[A_D_FRICTION] += d_fric
    s.acc[A_D_CONTACT] += d_cont
    s.acc[A_W_BOUNDARY] += w_bound


@njit(cache=True, error_model="numpy", inline="always")
def finish_step(s, p, t, v_feed, sleep):
    """The end of a step of every method: the clock, the fed length and the insertion of a
    fed particle, the sleep boundary (``sleep``: None or True, as in :func:`advance`)."""
    dt = p[P_DT]
    s.acc[A_TIME] = t + dt
    s.counts[C_STEPS] += 1
    if p[P_FEED] > 0.0:
        s.acc[A_FED] += v_feed * dt
        _insert_if_due(s, p)
    if sleep is not None:
        sleeping.after_step(s, p)


@njit(cache=True, error_model="numpy", inline="always")
def _log_landing(s, i, t, gap):
    """Mark particle i landed; a touchdown is logged if it lands more than ``gap``
    particles above the highest landed one (a new fold, not the sheet's own contact)."""
    s.flags[i] = s.flags[i] | LANDED
    top_landed = s.counts[C_TOP_LANDED]
    if i > top_landed + gap:
        k = s.counts[C_TOUCHDOWNS]
        if k < s.events.shape[0]:
            s.events[k, 0] = t
            s.events[k, 1] = i
        s.counts[C_TOUCHDOWNS] = k + 1
    if i > top_landed:
        s.counts[C_TOP_LANDED] = i


@njit(cache=True, error_model="numpy", inline="always")
def _landings(s, awake, n, t, gap):
    """Log the particles of ``awake .. n-1`` that touch the ground for the first time.

    Run before the move (the test is on the step's start positions), and only in the
    rare steps where the move before left such a particle (a particle lands once).
    """
    for ii in range(n - awake):
        i = ii + awake
        if s.pos[i, 1] < 0.0 and not (s.flags[i] & LANDED):
            _log_landing(s, i, t, gap)


@njit(cache=True, error_model="numpy", inline="always")
def _update(s, i, fx, fy, lam, m, ground, k_c, c_n, mu_f, model, dt):
    """Move particle i under the force (fx, fy); returns its ledger increments.

    (numerical damping, friction, contact damping dissipation, boundary work) and whether
    it ends the step below the ground, not yet landed (its landing is logged next step).
    Written with selects, no branches: the update loop vectorises.  A particle off the
    ground gets f_n = 0 and so no friction; a held component keeps its velocity, and the
    constraint force -F does the work ``-F v dt`` instead of the dampings.
    """
    x = s.pos[i, 0]  # x and y loaded together: one vector load for both
    y = s.pos[i, 1]
    vx = s.vel[i, 0]
    vy = s.vel[i, 1]
    fl = s.flags[i]
    held_x = (fl & HELD_X) != 0
    held_y = (fl & HELD_Y) != 0
    f_n, f_dash = contact.normal_force(y, vy, k_c, c_n) if ground else (0.0, 0.0)
    fy += f_n
    trial = (1.0 - lam) * vx + fx / m * dt
    ff = contact.friction_force(f_n, trial, m, dt, mu_f, model)
    free_x = trial + ff / m * dt
    free_y = (1.0 - lam) * vy + fy / m * dt
    vx_new = vx if held_x else free_x
    vy_new = vy if held_y else free_y
    d_num = ((0.0 if held_x else lam * m * vx * 0.5 * (vx + free_x))
             + (0.0 if held_y else lam * m * vy * 0.5 * (vy + free_y)))
    d_fric = 0.0 if held_x else -ff * 0.5 * (vx + free_x) * dt
    d_cont = 0.0 if held_y else -f_dash * 0.5 * (vy + free_y) * dt
    w_bound = -((fx * vx * dt if held_x else 0.0) + (fy * vy * dt if held_y else 0.0))
    s.vel[i, 0] = vx_new
    s.vel[i, 1] = vy_new
    y_new = y + vy_new * dt
    s.pos[i, 0] = x + vx_new * dt
    s.pos[i, 1] = y_new
    lands = ground & (y_new < 0.0) & ((fl & LANDED) == 0)
    return d_num, d_fric, d_cont, w_bound, lands


# rows of the scratch array ``state.work`` (of its WORK_ROWS, the last two are unused)
W_EX, W_EY, W_INV_L, W_TENSION, W_SHEAR_TOP, W_SHEAR_BOTTOM = range(6)
N_ROWS = 6


@njit(cache=True, error_model="numpy", inline="always")
def _resultants(pos, vel, n, p, w, awake=0):
    """Each segment's tension and shear, in the rows of ``w`` (see :func:`_resultant`).

    Two loops with independent iterations (segments, bending elements) over contiguous
    rows: no store-to-load chain between iterations, and the compiler vectorises them.
    Only what acts on particles ``awake ..`` is evaluated (the others are asleep).
    Returns (axial damping power, bending damping power, largest |theta|).
    """
    a0 = p[P_A0]
    inv_a0 = 1.0 / a0
    k_a, c_a, k_b, c_b = p[P_KA], p[P_CA], p[P_KB], p[P_CB]
    paper_form = p[P_BENDING_PAPER] > 0.0
    d_axial = 0.0
    d_bend = 0.0
    max_angle = 0.0
    # loops written as range(count) + offset: numba's range(start, stop) costs ~15 %
    # here (measured), the form below vectorises as well as range(stop)
    lo = max(awake - 2, 0)
    for jj in range(n - 1 - lo):
        j = jj + lo
        ex, ey, inv, tension, pw = axial.segment(pos, vel, j, a0, k_a, c_a)
        w[W_EX, j] = ex
        w[W_EY, j] = ey
        w[W_INV_L, j] = inv
        w[W_TENSION, j] = tension
        d_axial = _plus(d_axial, pw)
    # a zero "segment" n-1 above the top particle, so that its resultant is zero
    for row in (W_EX, W_EY, W_TENSION, W_SHEAR_TOP, W_SHEAR_BOTTOM):
        w[row, n - 1] = 0.0
    # no element below segment 0 or above segment n-2
    w[W_SHEAR_BOTTOM, 0] = 0.0
    if n >= 2:
        w[W_SHEAR_TOP, n - 2] = 0.0
    lo = max(awake - 1, 1)
    for jj in range(n - 1 - lo):
        j = jj + lo
        s1, s2, pw, angle = bending.element(vel, j, w[W_EX, j - 1], w[W_EY, j - 1],
                                            w[W_INV_L, j - 1], w[W_EX, j], w[W_EY, j],
                                            w[W_INV_L, j], inv_a0, k_b, c_b, paper_form)
        w[W_SHEAR_TOP, j - 1] = s1  # element j is at the top of segment j-1 (its lower arm)
        w[W_SHEAR_BOTTOM, j] = s2  # and at the bottom of segment j
        d_bend = _plus(d_bend, pw)
        max_angle = _larger(max_angle, angle)
    return d_axial, d_bend, max_angle


@njit(cache=True, error_model="numpy", inline="always")
def _resultant(w, j):
    """The force segment j exerts on particle j (on particle j+1: minus that).

    Its tension along it, and across it the shear put in by the bending elements at its
    ends; particle i's internal force is ``res[i] - res[i-1]`` (``res[n-1] = 0``).
    Evaluated in the update loop, where it is needed (no loop and rows of its own).
    """
    shear = w[W_SHEAR_TOP, j] - w[W_SHEAR_BOTTOM, j]
    return (w[W_TENSION, j] * w[W_EX, j] + shear * w[W_EY, j],
            w[W_TENSION, j] * w[W_EY, j] - shear * w[W_EX, j])


@njit(cache=True, error_model="numpy")
def internal_forces(pos, vel, p):
    """Axial + bending forces on each particle (the kernel's own evaluation; for tests)."""
    n = pos.shape[0]
    w = np.zeros((N_ROWS, n))
    out = np.zeros((n, 2))
    powers = _resultants(pos, vel, n, p, w)
    for i in range(n):
        rx, ry = _resultant(w, i)
        out[i, 0] += rx
        out[i, 1] += ry
        if i > 0:
            rx, ry = _resultant(w, i - 1)
            out[i, 0] -= rx
            out[i, 1] -= ry
    return out, powers[0], powers[1]


@njit(cache=True, error_model="numpy", inline="always")
def _move(s, p, awake, n, t):
    """Move particles awake .. n-1 under their resultants, gravity, ground and friction.

    Returns the step's (numerical damping, friction, contact damping, boundary work) and
    the number of particles whose landing is due at the start of the next step.
    """
    w = s.work
    dt = p[P_DT]
    m = p[P_MASS]
    weight = m * p[P_G]
    pull = m * p[P_GX]
    ground = p[P_GROUND] > 0.0
    model = int(p[P_FRICTION_MODEL])
    lam, k_c, c_n, mu_f = p[P_LAMBDA], p[P_KC], p[P_CN], p[P_MU_F]
    d_num = 0.0
    d_fric = 0.0
    d_cont = 0.0
    w_bound = 0.0
    landings = 0
    # particle i's internal force is res[i] - res[i-1]
    prev_x, prev_y = _resultant(w, awake - 1) if awake > 0 else (0.0, 0.0)
    for ii in range(n - awake):
        i = ii + awake
        rx, ry = _resultant(w, i)
        a, b, c, d, lands = _update(s, i, rx - prev_x + pull, ry - prev_y - weight, lam, m,
                             ground, k_c, c_n, mu_f, model, dt)
        prev_x = rx
        prev_y = ry
        d_num = _plus(d_num, a)
        d_fric = _plus(d_fric, b)
        d_cont = _plus(d_cont, c)
        w_bound = _plus(w_bound, d)
        landings += lands
    return d_num, d_fric, d_cont, w_bound, landings


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def advance(s, p, nsteps, sleep=None):
    """Advance the state ``s`` by ``nsteps`` steps of the semi-implicit Euler scheme.

    ``sleep``: None (no sleeping) or True.  numba compiles each case separately and drops
    the sleeping code from the first (with it the loops start at a run-time index, ~10 %
    slower per particle-step, measured): see :func:`sleep_arg`.

    Per step: segment tensions and bending shears (from the old state), the touchdowns
    (if any are due), then one pass that gathers each particle's force, adds gravity,
    ground and friction, and moves it.

    Returns FULL, before the step, when a fed particle might not fit: grow and call again.
    """
    dt = p[P_DT]
    feeding = p[P_FEED] > 0.0
    w = s.work
    # rows of two: the compiler then knows particle i's x and y are at 2i and 2i+1, and
    # that the particle loops' loads and stores do not overlap (so it vectorises them)
    if s.pos.shape[1] != 2 or s.vel.shape[1] != 2:
        raise ValueError("positions and velocities must be (capacity, 2)")
    ground = p[P_GROUND] > 0.0
    gap = int(p[P_TOUCH_GAP])
    landing_due = True  # the state is new to this call: look for landings at once
    for _ in range(nsteps):
        n = s.counts[C_N]
        t = s.acc[A_TIME]
        if feeding and n + 1 >= s.pos.shape[0]:
            return FULL
        v_feed = move_feed(s, p, t, dt) if feeding else 0.0
        awake = 0
        if sleep is not None:
            awake = s.counts[C_ASLEEP]
        d_axial, d_bend, max_angle = _resultants(s.pos, s.vel, n, p, w, awake)
        if ground and landing_due:
            _landings(s, awake, n, t, gap)
        d_num, d_fric, d_cont, w_bound, landings = _move(s, p, awake, n, t)
        landing_due = landings > 0
        book(s, d_axial * dt, d_bend * dt, max_angle, d_num, d_fric, d_cont, w_bound)
        finish_step(s, p, t, v_feed, sleep)
        if sleep is not None and s.counts[C_ASLEEP] < awake:
            landing_due = True  # the woken particles were not moved in this step
    return OK


class SemiImplicitEuler:
    """``method = "reference"``: the paper's explicit scheme, compiled."""

    name = "reference"
    order = 1

    @staticmethod
    def auto_dt(derived: Derived) -> float:
        """dt = "auto": DT_SAFETY x the stability limit."""
        return DT_SAFETY * derived.dt_stable

    @staticmethod
    def max_dt(derived: Derived) -> tuple[float, str]:
        """The largest dt accepted, and what sets it (for the error message)."""
        return derived.dt_stable, (f"stability limit of semi-implicit Euler, set by the "
                                   f"{derived.dt_limiting_term} term")

    @staticmethod
    def advance(state, p, nsteps: int) -> int:
        return advance(state, p, nsteps, sleep_arg(p))


def sleep_arg(p: np.ndarray) -> bool | None:
    """The kernels' ``sleep`` argument: True when sleeping is on, else None."""
    return True if p[P_SLEEP_SPEED] > 0.0 else None
