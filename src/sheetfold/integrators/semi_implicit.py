"""The paper's integrator: semi-implicit (symplectic) Euler with numerical damping (Eqs. 8-9).

    v^{t+dt} = v^t (1 - lambda) + a^t dt,     r^{t+dt} = r^t + v^{t+dt} dt

First order, symplectic for lambda = 0 (energy error bounded, O(dt)), conditionally stable:
``K dt^2 + 2 C dt <= 4 m`` on the stiffest mode (see :func:`sheetfold.model.stability_limit`).

The whole time loop, feeding included, runs compiled; Python is only visited between
output frames.  The forces are the model's modules, reached through the hooks of
:mod:`sheetfold.forces.compose`.  Energy ledger per step (v_bar = (v_old + v_new) / 2):

* segment and hinge dampers, and the pair terms' (self-contact's dashpot and friction):
  their power at v_old, times dt (the pair terms' O(omega dt) difference from booking at
  v_bar: docs/ground.md, "The layers' dissipation in the budget");
* ground dashpot, friction and dissipative particle forces: ``-f v_bar dt`` (friction on a
  belt moving at u: ``-f (v_bar - u) dt``, and the belt's work ``f u dt`` is boundary work);
  numerical damping: ``lambda m v_old . v_bar``;
* held components: the constraint force R = m (v_new - v_old)/dt - F does work ``R v_bar dt``;
* inserted particles bring their kinetic, potential and elastic energy.

With these, kinetic energy changes exactly by the work of all forces over the step, so the
budget closes up to the O(dt) error of the conservative forces.

Speed: a step is three loops, over segments, hinges and particles (the update, which also
sums each segment's tension and shear into its resultant).  Each is free of branches and
of dependences between iterations, so the compiler vectorises it; the ledger sums are
vectorised reductions (partial sums: the ledger's round-off differs from a sequential
sum's, the motion does not).  Touchdowns are logged by a scalar loop of their own, run
only in the steps after a move that left a not yet landed particle below the ground.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..forces import compose as fc
from ..forces import ledger, pair_list
from ..model import Model
from ..state import C_ASLEEP, C_N, FULL, HELD_X, HELD_Y, LANDED, OK
from .base import Method
from ..feeding import belt_velocity, move_feed
from .step import (angle, book, finish_step, hinge, kernel_for, larger, log_landing, segment,
                   sleep_arg)


@njit(cache=True, error_model="numpy", inline="always")
def _landings(s, awake, n, t, gap):
    """Log the particles of ``awake .. n-1`` that touch the ground for the first time.

    Run before the move (the test is on the step's start positions), and only in the
    rare steps where the move before left such a particle (a particle lands once).
    """
    for ii in range(n - awake):
        i = ii + awake
        if s.pos[i, 1] < 0.0 and not (s.flags[i] & LANDED):
            log_landing(s, i, t, gap)


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _update(s, forces, i, fx, fy, tx, ty, lam, m, dt, u):
    """Move particle i under the internal force (fx, fy), the particle forces, the ground
    and friction (on the velocity relative to the ground, which moves at u); returns its ledger increments (numerical damping, friction, ground
    dashpot, boundary work, the dissipative particle forces' tuple) and whether it ends
    the step below the ground, not yet landed (its landing is logged next step).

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
    fx, fy, dissipative = fc.particle_force(forces, x, y, vx, vy, tx, ty, fx, fy)
    f_n, f_dash = fc.ground_force(forces, y, vy)
    fy += f_n
    trial = (1.0 - lam) * vx + fx / m * dt
    ff = fc.friction_force(forces, f_n, trial - u, m, dt)
    free_x = trial + ff / m * dt
    free_y = (1.0 - lam) * vy + fy / m * dt
    vx_new = vx if held_x else free_x
    vy_new = vy if held_y else free_y
    d_num = ((0.0 if held_x else lam * m * vx * 0.5 * (vx + free_x))
             + (0.0 if held_y else lam * m * vy * 0.5 * (vy + free_y)))
    d_fric = 0.0 if held_x else -ff * 0.5 * (vx + free_x) * dt  # its power in the lab frame
    d_cont = 0.0 if held_y else -f_dash * 0.5 * (vy + free_y) * dt
    w_bound = -((fx * vx * dt if held_x else 0.0) + (fy * vy * dt if held_y else 0.0))
    d_air = fc.particle_work(forces, dissipative, 0.5 * (vx + vx_new), 0.5 * (vy + vy_new), dt)
    s.vel[i, 0] = vx_new
    s.vel[i, 1] = vy_new
    y_new = y + vy_new * dt
    s.pos[i, 0] = x + vx_new * dt
    s.pos[i, 1] = y_new
    lands = fc.has_ground(forces) & (y_new < 0.0) & ((fl & LANDED) == 0)
    return d_num, d_fric, d_cont, w_bound, d_air, lands, 0.0 if held_x else ff


# rows of the scratch array ``state.work``
W_EX, W_EY, W_INV_L, W_TENSION, W_SHEAR_TOP, W_SHEAR_BOTTOM, W_PAIR_X, W_PAIR_Y = range(8)
N_ROWS = 6  # without the pair rows (for internal_forces)


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _pairs(s, forces, awake, n, pairs):
    """The pair terms' forces on particles awake .. n-1 into rows W_PAIR_X, W_PAIR_Y (no
    code at all for a model without pair terms), with the neighbour list ``pairs``
    (``forces.pair_list``) up to date; returns their ledger tuple (powers)."""
    if fc.has_pairs(forces):
        for i in range(awake, n):
            s.work[W_PAIR_X, i] = 0.0
            s.work[W_PAIR_Y, i] = 0.0
    # at a ~1e-7 s step the call costs about as much as the step (bench/self_contact.py):
    # made only where the list holds a pair
    if fc.pairs_idle(forces, pairs, n):
        return ledger.zero_pair_ledger(forces)
    return fc.pair_forces(forces, s.pos, s.vel, awake, n, s.work[W_PAIR_X], s.work[W_PAIR_Y],
                          pairs)


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _resultants(pos, vel, n, forces, w, history, dt, awake=0):
    """Each segment's tension and shear, in the rows of ``w`` (see :func:`_resultant`).

    Two loops with independent iterations (segments, hinges) over contiguous rows: no
    store-to-load chain between iterations, and the compiler vectorises them.  Only what
    acts on particles ``awake ..`` is evaluated (the others are asleep).
    Returns (segment ledger tuple, hinge ledger tuple, largest |theta|): powers.
    """
    d_seg = ledger.zero_segment_ledger(forces)
    d_hinge = ledger.zero_hinge_ledger(forces)
    max_angle = 0.0
    # loops written as range(count) + offset: numba's range(start, stop) costs ~15 %
    # here (measured), the form below vectorises as well as range(stop)
    lo = max(awake - 2, 0)
    for jj in range(n - 1 - lo):
        j = jj + lo
        ex, ey, inv, length, rate = segment(pos, vel, j)
        tension, power = fc.segment_tension(forces, length, rate, history, j)
        fc.advance_history(forces, history, j, length, rate, dt)
        w[W_EX, j] = ex
        w[W_EY, j] = ey
        w[W_INV_L, j] = inv
        w[W_TENSION, j] = tension
        d_seg = ledger.ledger_plus(d_seg, power)
    # a zero "segment" n-1 above the top particle, so that its resultant is zero
    for row in (W_EX, W_EY, W_TENSION, W_SHEAR_TOP, W_SHEAR_BOTTOM):
        w[row, n - 1] = 0.0
    # no hinge below segment 0 or above segment n-2
    w[W_SHEAR_BOTTOM, 0] = 0.0
    if n >= 2:
        w[W_SHEAR_TOP, n - 2] = 0.0
    lo = max(awake - 1, 1)
    for jj in range(n - 1 - lo):
        j = jj + lo
        e1x, e1y, inv1 = w[W_EX, j - 1], w[W_EY, j - 1], w[W_INV_L, j - 1]
        e2x, e2y, inv2 = w[W_EX, j], w[W_EY, j], w[W_INV_L, j]
        theta = angle(e1x, e1y, e2x, e2y)
        theta_dot, w1, w2 = hinge(vel, j, e1x, e1y, inv1, e2x, e2y, inv2, theta)
        s1, s2, power = fc.hinge_shears(forces, theta, theta_dot, w1, w2, inv1, inv2,
                                        history, j)
        fc.advance_hinge_history(forces, history, j, theta, theta_dot, dt)
        w[W_SHEAR_TOP, j - 1] = s1  # hinge j is at the top of segment j-1 (its lower arm)
        w[W_SHEAR_BOTTOM, j] = s2  # and at the bottom of segment j
        d_hinge = ledger.ledger_plus(d_hinge, power)
        max_angle = larger(max_angle, abs(theta))
    return d_seg, d_hinge, max_angle



@njit(cache=True, error_model="numpy", inline="always")
def _resultant(w, j):
    """The force segment j exerts on particle j (on particle j+1: minus that).

    Its tension along it, and across it the shear put in by the hinges at its ends;
    particle i's internal force is ``res[i] - res[i-1]`` (``res[n-1] = 0``).
    Evaluated in the update loop, where it is needed (no loop and rows of its own).
    """
    shear = w[W_SHEAR_TOP, j] - w[W_SHEAR_BOTTOM, j]
    return (w[W_TENSION, j] * w[W_EX, j] + shear * w[W_EY, j],
            w[W_TENSION, j] * w[W_EY, j] - shear * w[W_EX, j])


@njit(error_model="numpy")  # not cached: see step.kernel_for
def internal_forces(pos, vel, forces):
    """Segment + hinge forces on each particle (the kernel's own evaluation; for tests),
    and the ledger powers (segments, hinges)."""
    n = pos.shape[0]
    w = np.zeros((N_ROWS, n))
    out = np.zeros((n, 2))
    d_seg, d_hinge, _ = _resultants(pos, vel, n, forces, w, np.zeros((0, n)), 0.0)
    for i in range(n):
        rx, ry = _resultant(w, i)
        out[i, 0] += rx
        out[i, 1] += ry
        if i > 0:
            rx, ry = _resultant(w, i - 1)
            out[i, 0] -= rx
            out[i, 1] -= ry
    return out, d_seg, d_hinge


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _move(s, c, forces, awake, n, u):
    """Move particles awake .. n-1 under their resultants, the particle forces, the ground
    (moving at u along x) and friction.

    Returns the step's (numerical damping, friction, ground dashpot, boundary work,
    particle-force ledger tuple), the number of particles whose landing is due at the
    start of the next step and, with pair terms, the largest |v|^2 of those moved (each
    moved by exactly v dt: the neighbour list's bound, ``pair_list.update``).
    """
    w = s.work
    dt = c.dt
    m = c.mass
    lam = c.lam
    d_num = 0.0
    d_fric = 0.0
    d_cont = 0.0
    w_bound = 0.0
    d_part = ledger.zero_particle_ledger(forces)
    landings = 0
    f_fric = 0.0  # the friction forces' sum
    fastest = 0.0
    # particle i's internal force is res[i] - res[i-1]; the sheet's direction there is
    # the sum of its segments' unit vectors (for the particle forces that need it)
    prev_x, prev_y = _resultant(w, awake - 1) if awake > 0 else (0.0, 0.0)
    prev_ex = w[W_EX, awake - 1] if awake > 0 else 0.0
    prev_ey = w[W_EY, awake - 1] if awake > 0 else 0.0
    for ii in range(n - awake):
        i = ii + awake
        rx, ry = _resultant(w, i)
        fx = rx - prev_x
        fy = ry - prev_y
        if fc.has_pairs(forces):  # a compile-time constant: no code without pair terms
            fx += w[W_PAIR_X, i]
            fy += w[W_PAIR_Y, i]
        ex = w[W_EX, i]
        ey = w[W_EY, i]
        a, b, d, e, f, lands, ff = _update(s, forces, i, fx, fy, ex + prev_ex, ey + prev_ey, lam,
                                       m, dt, u)
        prev_x = rx
        prev_y = ry
        prev_ex = ex
        prev_ey = ey
        d_num = ledger.plus(d_num, a)
        d_fric = ledger.plus(d_fric, b)
        d_cont = ledger.plus(d_cont, d)
        w_bound = ledger.plus(w_bound, e)
        d_part = ledger.ledger_plus(d_part, f)
        landings += lands
        f_fric = ledger.plus(f_fric, ff)
        if fc.has_pairs(forces):  # (a compile-time constant)
            # (here, not in a loop of its own: that cost ~2 us a step more, measured)
            fastest = larger(fastest, s.vel[i, 0] * s.vel[i, 0] + s.vel[i, 1] * s.vel[i, 1])
    # on a belt (u != 0) friction's lab-frame work -d_fric is the belt's work u F dt plus
    # what it dissipates relative to the belt: book them apart (exact zeros for u = 0)
    belt_work = u * f_fric * dt
    return d_num, d_fric + belt_work, d_cont, w_bound + belt_work, d_part, landings, fastest


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def advance(s, c, forces, nsteps, sleep=None, pairs=None):
    """Advance the state ``s`` by ``nsteps`` steps of the semi-implicit Euler scheme.

    ``c``: the integrators' constants (:class:`sheetfold.state.Constants`); ``forces``:
    the model's tuple of module constants.  ``sleep``: None (no sleeping) or True.
    ``pairs``: the pair modules' neighbour list (``forces.pair_list``; None without).  numba
    compiles each case separately and drops the sleeping code from the first (with it the
    loops start at a run-time index, ~10 % slower per particle-step, measured).

    Per step: segment tensions and hinge shears (from the old state), the touchdowns
    (if any are due), then one pass that gathers each particle's force, adds the particle
    forces, ground and friction, and moves it.

    Returns FULL, before the step, when a fed particle might not fit: grow and call again.
    """
    dt = c.dt
    feeding = c.feeding > 0.0
    w = s.work
    # rows of two: the compiler then knows particle i's x and y are at 2i and 2i+1, and
    # that the particle loops' loads and stores do not overlap (so it vectorises them)
    if s.pos.shape[1] != 2 or s.vel.shape[1] != 2:
        raise ValueError("positions and velocities must be (capacity, 2)")
    gap = int(c.touch_gap)
    landing_due = True  # the state is new to this call: look for landings at once
    moved = np.inf  # the largest displacement in the last step (none yet in this call)
    for _ in range(nsteps):
        n = s.counts[C_N]
        t = s.acc[0]
        if feeding and n + 1 >= s.pos.shape[0]:
            return FULL
        v_feed = move_feed(s, c, t, dt) if feeding else 0.0
        u = belt_velocity(c, t, dt)
        awake = 0
        if sleep is not None:
            awake = s.counts[C_ASLEEP]
        d_seg, d_hinge, max_angle = _resultants(s.pos, s.vel, n, forces, w, s.history, dt,
                                                awake)
        # the list's call only where its inline test cannot keep it (most steps need no
        # call: a call and the list's reference counts cost about as much as the step)
        if not fc.pair_list_kept(forces, pairs, n, moved):
            pairs = fc.pair_list(forces, pairs, s.pos, n, 0.0)  # (the test booked the step)
        d_pair = _pairs(s, forces, awake, n, pairs)
        if fc.has_ground(forces) and landing_due:
            _landings(s, awake, n, t, gap)
        d_num, d_fric, d_cont, w_bound, d_part, landings, fastest = _move(s, c, forces, awake,
                                                                          n, u)
        landing_due = landings > 0
        moved = max(np.sqrt(fastest), abs(u)) * dt  # the asleep ones are carried at u
        book(s, max_angle, d_num, w_bound)
        ledger.book(s, forces, (d_seg, d_hinge, d_part, (d_cont,), (d_fric,), d_pair),
                (dt, dt, 1.0, 1.0, 1.0, dt))
        finish_step(s, c, forces, t, v_feed, sleep, awake, u)
        if sleep is not None and s.counts[C_ASLEEP] < awake:
            landing_due = True  # the woken particles were not moved in this step
    return OK


class SemiImplicitEuler(Method):
    """``method = "reference"``: the paper's explicit scheme, compiled."""

    name = "reference"
    order = 1

    @staticmethod
    def advance(state, c, model: Model, nsteps: int) -> int:
        # an argument only for a model that keeps one; its skin the reference's
        pairs = model.pair_list(len(state.pos), pair_list.SKIN * pair_list.REFERENCE_SKIN)
        return kernel_for(advance, model)(state, c, model.forces, nsteps, sleep_arg(c),
                                          *(() if pairs is None else (pairs,)))
