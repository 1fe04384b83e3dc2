"""Stiff-aware integrators: the axial springs, their dashpots and the ground contact implicit.

The paper's explicit scheme needs dt ~ 1e-7 s because of the contact spring
(k_c = 1000 k_a) and the axial waves (sqrt(E/rho) ~ 866 m/s); the physics of folding
(bending, gravity, inertia at the fold scale) lives on time scales a thousand times longer.
These methods treat the stiff terms implicitly and bending explicitly, so dt is set by the
bending kicks and by accuracy, not by the stiff terms (docs/methods.md has the details and
the measurements).

One step (``x``, ``v`` at t; held components keep their velocity; feeding as the reference):

1. **Bending kick** (explicit): ``v1 = v + kappa dt B(x, v) / m``, B the bending force
   (elastic + viscous, `bending.element`); kappa = 1 for particles at the ground.
2. **Implicit stage** for the stiff forces S (axial springs and dashpots, contact), gravity
   and the numerical damping ``lambda``::

       m (v* - v1) = dt [ S(x + alpha dx, v1 + theta dv) + m g ] - lambda m v1
       dx = dt (v1 + theta dv)            (the position increment, dv = v* - v1)

   one Newton step about the predictor ``x + alpha dt v1`` (exact Hessian of the springs,
   2x2 blocks ``k_a [(1 - a0/l) I + (a0/l) e e^T]`` with the negative transverse part of
   compressed segments dropped, ``c_a e e^T`` for the dashpots): a block-tridiagonal
   system, symmetric in ``w = theta dv``, solved in O(N) by block Thomas elimination from
   both ends at once (a twisted factorisation meeting at the highest landed particle: the
   two chains of dependent divisions run side by side on the core, :func:`_solve`).
   Contact: the particles predicted below the ground get the contact spring and dashpot at
   the end of the step; an active set releases those the ground would pull and adds those
   that end below it; an impact leaves with the reference law's rebound (`restitution`).
3. **Friction** after the normal solve, in closed form per particle (`contact.friction_force`).
4. **Positions** ``x += dx``; a second bending kick ``(1 - kappa) dt B(x+, v+) / m``.

Schemes (alpha, theta, kappa away from the ground):

* ``implicit-euler`` (1, 1, 1): linearly implicit Euler + symplectic Euler bending. Order 1.
* ``implicit-verlet`` (1, 1, 1/2): the backward-Euler stage in a Strang splitting with
  velocity-Verlet bending kicks.  Order 1; L-stable on the stiff terms.
* ``implicit-midpoint`` (1/2, 1/2, 1/2), ``method = "fast"``: implicit midpoint with
  energy-momentum springs in the Strang splitting.  Order 2 and energy conserving for the
  conservative forces away from the ground; the particles at the ground use theta = 1.

Energy ledger (the reference's slots; each work with the stage's mean velocity, so kinetic
energy changes exactly by the work done): dampers, friction, the held components'
constraint work, lambda, inserted energy (`_insert_if_due`); the contact as one element
(``dissipated_contact_damping`` = minus its work minus the change of its energy); and in
``dissipated_numerical_damping`` the energy the implicit stage does not conserve (minus the
work of its springs and gravity minus the change of their energy, exactly per element).
The budget residual is the error of the explicit bending kicks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..feeding import move_feed
from ..forces import compose as fc
from ..forces import contact
from ..model import Model
from ..state import A_TIME, C_ASLEEP, C_N, C_TOP_LANDED, FULL, HELD_X, HELD_Y, LANDED, OK
from .base import Method
from .step import angle, book, finish_step, hinge, kernel_for, log_landing, segment, sleep_arg


EULER = 0
MIDPOINT = 1
VERLET = 2

#: Active-set passes for the contact per step (each re-solves from the first change).
MAX_CONTACT_PASSES = 8

# scratch columns (one row per particle; segment j's data on row j)
_WX, _WY = 0, 1  # w = theta dv
_TH = 2  # theta of the particle (1/2 or 1); also the first kick's factor
_CS = 3  # contact state: 0 free, 1 active, 2 released this step
_DA, _DB, _DC = 4, 5, 6  # inverse of the eliminated diagonal block (symmetric)
_RX, _RY = 7, 8  # eliminated right-hand side
_UXX, _UXY, _UYX, _UYY = 9, 10, 11, 12  # off-diagonal block S_{j, j+1}
_EX, _EY, _LEN, _TS, _TD = 13, 14, 15, 16, 17  # segment j at the predictor
_SXX, _SXY, _SYY = 18, 19, 20  # diagonal block without contact
_BX, _BY = 21, 22  # right-hand side without contact
_PX, _PY = 23, 24  # predictor positions x + alpha dt v1
_YE = 25  # contact predictor y + dt v1_y
_KP = 26  # kappa: the first bending kick's fraction (the second kick gives 1 - kappa)
_LEND = 27  # segment j's length at the end of the step (the next step's start)
_ITH = 28  # 1 / theta (2 or 1: exact)
_EXX, _EXY, _EYY, _EINV = 29, 30, 31, 32  # the eliminated diagonal block and 1/det
_TX = 33  # (33, 34): the sheet's direction, kept for dissipative particle forces
N_SCRATCH = 35


# what the bending scratch holds for the current positions (:func:`_bending`)
NOTHING, GEOMETRY, ANGLES = 0, 1, 2

# rows of the bending scratch (quantity-major: each loop streams contiguous rows)
_B_EX, _B_EY, _B_INV, _B_LOW, _B_HIGH, _B_THETA = range(6)
N_BENDING_ROWS = 6


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _bending(pos, vel, n, forces, bw, awake, known):
    """Bending elements from the current state (`axial.segment` geometry, `bending.element`);
    only those acting on particles ``awake ..`` (the others are asleep).

    ``known``: what the scratch already holds for these positions, so that it is not
    computed again (the same numbers, a square root, a division or an arctangent fewer per
    particle): NOTHING; GEOMETRY, the segments' unit vectors and 1/l (rows _B_EX ..
    _B_INV, which the ledger sweep writes for the new positions); or ANGLES too (row
    _B_THETA, the positions of the previous step's second kick: only the velocities
    changed since).

    Leaves element j's shear on its lower and upper arm in rows _B_LOW, _B_HIGH (zero at
    the ends); particle i's bending force is then res_i - res_{i-1} with
    res_j = (low_{j+1} - high_j) (e_y, -e_x) (see :func:`_kick`).
    Returns (the hinges' ledger tuple: powers, largest |theta|).
    """
    for j in range(max(awake - 2, 0) if known == NOTHING else n - 1, n - 1):
        ex, ey, inv, _, _ = segment(pos, vel, j)
        bw[_B_EX, j] = ex
        bw[_B_EY, j] = ey
        bw[_B_INV, j] = inv
    bw[_B_LOW, 0] = 0.0
    bw[_B_HIGH, 0] = 0.0
    bw[_B_LOW, n - 1] = 0.0
    bw[_B_HIGH, n - 1] = 0.0
    d_bend = fc.zero_hinge_ledger(forces)
    max_angle = 0.0
    for j in range(max(awake - 1, 1), n - 1):
        if known == ANGLES:
            theta = bw[_B_THETA, j]
        else:
            theta = angle(bw[_B_EX, j - 1], bw[_B_EY, j - 1], bw[_B_EX, j], bw[_B_EY, j])
            bw[_B_THETA, j] = theta
        e1x, e1y, inv1 = bw[_B_EX, j - 1], bw[_B_EY, j - 1], bw[_B_INV, j - 1]
        e2x, e2y, inv2 = bw[_B_EX, j], bw[_B_EY, j], bw[_B_INV, j]
        theta_dot, w1, w2 = hinge(vel, j, e1x, e1y, inv1, e2x, e2y, inv2, theta)
        s1, s2, power = fc.hinge_shears(forces, theta, theta_dot, w1, w2, inv1, inv2)
        bw[_B_LOW, j] = s1
        bw[_B_HIGH, j] = s2
        d_bend = fc.ledger_add(d_bend, power)
        max_angle = max(max_angle, abs(theta))
    return d_bend, max_angle


@njit(cache=True, error_model="numpy", inline="always")
def _bending_resultant(bw, i, n):
    """The bending force segment i exerts on particle i (minus that on particle i+1)."""
    if i < 0 or i >= n - 1:
        return 0.0, 0.0
    shear = bw[_B_LOW, i + 1] - bw[_B_HIGH, i]
    return shear * bw[_B_EY, i], -shear * bw[_B_EX, i]


@njit(cache=True, error_model="numpy", inline="always")
def _kick(s, bw, scr, n, dt, m, second, awake):
    """Bending kick v += f dt B / m; f = theta (first kick) or 1 - theta (second).

    Held components keep their velocity; returns the constraint forces' work on them.
    """
    w_bound = 0.0
    prev_x, prev_y = _bending_resultant(bw, awake - 1, n)
    for i in range(awake, n):
        rx, ry = _bending_resultant(bw, i, n)
        bx = rx - prev_x
        by = ry - prev_y
        prev_x = rx
        prev_y = ry
        f = scr[i, _KP]
        if second:
            f = 1.0 - f
        if f == 0.0:
            continue
        h = f * dt
        fl = s.flags[i]
        if fl & HELD_X:
            w_bound -= bx * s.vel[i, 0] * h
        else:
            s.vel[i, 0] += bx / m * h
        if fl & HELD_Y:
            w_bound -= by * s.vel[i, 1] * h
        else:
            s.vel[i, 1] += by / m * h
    return w_bound


@njit(cache=True, error_model="numpy", inline="always")
def _hold(scr, i, n, x, y):
    """Make component x and/or y of particle i an identity row and column (w = 0)."""
    if x:
        scr[i, _SXX] = 1.0
        scr[i, _SXY] = 0.0
        scr[i, _BX] = 0.0
        if i > 0:  # column x of S_{i-1, i}
            scr[i - 1, _UXX] = 0.0
            scr[i - 1, _UYX] = 0.0
        if i < n - 1:  # row x of S_{i, i+1}
            scr[i, _UXX] = 0.0
            scr[i, _UXY] = 0.0
    if y:
        scr[i, _SYY] = 1.0
        scr[i, _SXY] = 0.0
        scr[i, _BY] = 0.0
        if i > 0:
            scr[i - 1, _UXY] = 0.0
            scr[i - 1, _UYY] = 0.0
        if i < n - 1:
            scr[i, _UYX] = 0.0
            scr[i, _UYY] = 0.0


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _build(s, scr, bw, awake, n, c, forces, dt, alpha, lam, same_chain):
    """The implicit stage's block-tridiagonal system (without the contact terms), rows lo..

    Row i: (m / theta_i) w_i + sum_j G_j (w_i - w_other) = dt F(x + alpha dt v1, v1)
    - lambda m v1_i, with G_j = dt (dt alpha K_j + C_j) at the predictor; held components
    become identity rows and columns, and so does row lo when it is the last sleeping
    particle (lo = awake - 1), the fixed end of the awake part.
    """
    lo = max(awake - 1, 0)
    m = c.mass
    pos = s.pos
    vel = s.vel
    for i in range(lo, n):
        scr[i, _PX] = pos[i, 0] + alpha * dt * vel[i, 0]
        scr[i, _PY] = pos[i, 1] + alpha * dt * vel[i, 1]
        scr[i, _YE] = pos[i, 1] + dt * vel[i, 1]
        d = m * scr[i, _ITH]
        scr[i, _SXX] = d
        scr[i, _SXY] = 0.0
        scr[i, _SYY] = d
        # the sheet's direction at i: its segments' unit vectors at x (the bending's)
        tx = (bw[_B_EX, i - 1] if i > 0 else 0.0) + (bw[_B_EX, i] if i < n - 1 else 0.0)
        ty = (bw[_B_EY, i - 1] if i > 0 else 0.0) + (bw[_B_EY, i] if i < n - 1 else 0.0)
        fc.keep_direction(forces, scr, i, _TX, tx, ty)
        bx, by, _ = fc.particle_impulse(forces, dt, pos[i, 0], pos[i, 1], vel[i, 0],
                                        vel[i, 1], tx, ty)
        scr[i, _BX] = bx - lam * m * vel[i, 0]
        scr[i, _BY] = by - lam * m * vel[i, 1]
    pe = scr[:, _PX:_PY + 1]
    for j in range(lo, n - 1):
        ex, ey, inv, sqrt_length, rate = segment(pe, vel, j)
        tension, _ = fc.segment_tension(forces, sqrt_length, rate, s.history, j)
        length = 1.0 / inv
        ts = fc.spring_tension(forces, length)
        td = tension - ts
        if alpha != 1.0:
            # energy-momentum form (Simo & Tarnow 1992): the tension of the mean length
            # l_bar = (l_0 + l_1)/2 along the mid-step chord d_m, force k_a (1 - a0/l_bar) d_m.
            # Its work over the step is exactly minus the change of k_a (l - a0)^2/2; the
            # chord itself is shorter than l_bar by ~l (omega dt)^2/8 on a rotating segment,
            # a spurious compression the plain midpoint rule would feel.
            d0x = pos[j + 1, 0] - pos[j, 0]
            d0y = pos[j + 1, 1] - pos[j, 1]
            d1x = 2.0 * (pe[j + 1, 0] - pe[j, 0]) - d0x
            d1y = 2.0 * (pe[j + 1, 1] - pe[j, 1]) - d0y
            # l_0: the last step's end length while the chain is the same (the ledger's)
            l_0 = scr[j, _LEND] if same_chain else math.sqrt(d0x * d0x + d0y * d0y)
            l_bar = 0.5 * (l_0 + math.sqrt(d1x * d1x + d1y * d1y))
            ts = fc.spring_tension(forces, l_bar) * length / l_bar
            length = l_bar
        scr[j, _EX] = ex
        scr[j, _EY] = ey
        scr[j, _LEN] = length
        scr[j, _TS] = ts
        scr[j, _TD] = td
        k_along, kperp, c_along = fc.segment_stiffness(forces, inv)
        g_i = dt * dt * alpha * kperp
        g_e = dt * (dt * alpha * (k_along - kperp) + c_along)
        gxx = g_i + g_e * ex * ex
        gxy = g_e * ex * ey
        gyy = g_i + g_e * ey * ey
        scr[j, _SXX] += gxx
        scr[j, _SXY] += gxy
        scr[j, _SYY] += gyy
        scr[j + 1, _SXX] += gxx
        scr[j + 1, _SXY] += gxy
        scr[j + 1, _SYY] += gyy
        scr[j, _UXX] = -gxx
        scr[j, _UXY] = -gxy
        scr[j, _UYX] = -gxy
        scr[j, _UYY] = -gyy
        fx = dt * (ts + td) * ex
        fy = dt * (ts + td) * ey
        scr[j, _BX] += fx
        scr[j, _BY] += fy
        scr[j + 1, _BX] -= fx
        scr[j + 1, _BY] -= fy
    # held components: w = 0 (identity row and column)
    for i in range(lo, n):
        fl = s.flags[i]
        if fl & (HELD_X | HELD_Y):
            _hold(scr, i, n, fl & HELD_X, fl & HELD_Y)
    if awake > 0:
        _hold(scr, lo, n, True, True)


@njit(cache=True, error_model="numpy", inline="always")
def _reduce(dxx, dxy, dyy, rx, ry, pxx, pxy, pyy, p_inv, prx, pry, cxx, cxy, cyx, cyy):
    """Eliminate an eliminated neighbour row p from a row: D -= C^T D_p^-1 C and
    r -= C^T D_p^-1 r_p, C the coupling block (p's components x the row's).

    D_p^-1 = adj(D_p) / det_p: the products with the adjugate do not wait for p's division
    (``p_inv`` = 1 / det_p), so the chain of dependent operations from row to row is a
    division, one multiply-add and a determinant.
    """
    axx = pyy * cxx - pxy * cyx  # adj(D_p) C
    axy = pyy * cxy - pxy * cyy
    ayx = pxx * cyx - pxy * cxx
    ayy = pxx * cyy - pxy * cxy
    arx = pyy * prx - pxy * pry  # adj(D_p) r_p
    ary = pxx * pry - pxy * prx
    return (dxx - (cxx * axx + cyx * ayx) * p_inv,
            dxy - (cxx * axy + cyx * ayy) * p_inv,
            dyy - (cxy * axy + cyy * ayy) * p_inv,
            rx - (cxx * arx + cyx * ary) * p_inv,
            ry - (cxy * arx + cyy * ary) * p_inv)


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _solve(scr, lo, k, n, lo_from, hi_from, dt, forces, vel):
    """Twisted block Thomas on rows lo..n-1: eliminate up from row lo and down from row
    n-1 towards row k (the two chains of dependent divisions run side by side), solve row
    k, back-substitute out from it.  Rows lo_from..k-1 and hi_from..k+1 are (re-)eliminated,
    the others are kept (the contact's active set changed only there).

    Active contacts (scratch _CS == 1) add the ground's stage stiffness, dt (dt k_c + c_n),
    and its force at the predictor, dt (-k_c (y + dt v1_y) - c_n v1_y), to their y row.
    """
    contact_diag = fc.ground_stage_stiffness(forces, dt)
    last_step = max(k - lo_from, hi_from - k)
    for step in range(last_step + 1):
        for side in range(3):  # up chain, down chain, row k (after both)
            if side == 0:
                i = lo_from + step
                if i >= k:
                    continue
            elif side == 1:
                i = hi_from - step
                if i <= k:
                    continue
            else:
                if step < last_step:
                    continue
                i = k
            dxx = scr[i, _SXX]
            dxy = scr[i, _SXY]
            dyy = scr[i, _SYY]
            rx = scr[i, _BX]
            ry = scr[i, _BY]
            if scr[i, _CS] == 1.0:
                dyy += contact_diag
                ry += dt * fc.ground_stage_force(forces, scr[i, _YE], vel[i, 1])
            if side != 1 and i > lo:  # from below: C = S_{i-1, i} = U_{i-1}
                j = i - 1
                dxx, dxy, dyy, rx, ry = _reduce(
                    dxx, dxy, dyy, rx, ry, scr[j, _EXX], scr[j, _EXY], scr[j, _EYY],
                    scr[j, _EINV], scr[j, _RX], scr[j, _RY],
                    scr[j, _UXX], scr[j, _UXY], scr[j, _UYX], scr[j, _UYY])
            if side != 0 and i < n - 1:  # from above: C = S_{i+1, i} = U_i^T
                j = i + 1
                dxx, dxy, dyy, rx, ry = _reduce(
                    dxx, dxy, dyy, rx, ry, scr[j, _EXX], scr[j, _EXY], scr[j, _EYY],
                    scr[j, _EINV], scr[j, _RX], scr[j, _RY],
                    scr[i, _UXX], scr[i, _UYX], scr[i, _UXY], scr[i, _UYY])
            inv = 1.0 / (dxx * dyy - dxy * dxy)
            scr[i, _EXX] = dxx
            scr[i, _EXY] = dxy
            scr[i, _EYY] = dyy
            scr[i, _EINV] = inv
            scr[i, _DA] = dyy * inv
            scr[i, _DB] = -dxy * inv
            scr[i, _DC] = dxx * inv
            scr[i, _RX] = rx
            scr[i, _RY] = ry
    # back-substitution: w_k, then out along both chains; (wdx, wdy) and (wux, wuy) are the
    # w of the last row solved below and above k
    wdx = 0.0
    wdy = 0.0
    wux = 0.0
    wuy = 0.0
    for step in range(max(k - lo, n - 1 - k) + 1):
        for side in range(2):
            i = k - step if side == 0 else k + step
            if i < lo or i > n - 1 or (side == 1 and step == 0):
                continue
            rx = scr[i, _RX]
            ry = scr[i, _RY]
            if side == 0 and step > 0:  # r_i - S_{i, i+1} w_{i+1} (row k: neither)
                rx -= scr[i, _UXX] * wdx + scr[i, _UXY] * wdy
                ry -= scr[i, _UYX] * wdx + scr[i, _UYY] * wdy
            elif side == 1:  # r_i - S_{i, i-1} w_{i-1}, S_{i, i-1} = U_{i-1}^T
                j = i - 1
                rx -= scr[j, _UXX] * wux + scr[j, _UYX] * wuy
                ry -= scr[j, _UXY] * wux + scr[j, _UYY] * wuy
            wx = scr[i, _DA] * rx + scr[i, _DB] * ry
            wy = scr[i, _DB] * rx + scr[i, _DC] * ry
            scr[i, _WX] = wx
            scr[i, _WY] = wy
            if side == 1 or step == 0:  # row k starts the chain above it too
                wux = wx
                wuy = wy
            if side == 0:
                wdx = wx
                wdy = wy


@njit(error_model="numpy", inline="always")  # not cached: see step.kernel_for
def _contact_changes(s, scr, awake, n, dt, forces):
    """Update the active set from the last solve; returns the first and the last changed
    row (n, -1: none)."""
    first = n
    last = -1
    for i in range(awake, n):
        cs = scr[i, _CS]
        if cs == 2.0 or (s.flags[i] & HELD_Y):
            continue
        vy = s.vel[i, 1] + scr[i, _WY]
        y_end = scr[i, _YE] + dt * scr[i, _WY]
        if cs == 1.0:
            if fc.ground_stage_force(forces, y_end, vy) <= 0.0:  # the ground would pull: release
                scr[i, _CS] = 2.0
                first = min(first, i)
                last = i
        elif y_end < 0.0:
            scr[i, _CS] = 1.0
            first = min(first, i)
            last = i
    return first, last


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def advance(s, c, forces, nsteps, scheme, restitution, scr, bw, sleep=None):
    """Advance ``s`` by ``nsteps`` steps of the implicit scheme (EULER or MIDPOINT).

    ``restitution``: the rebound of an impact (:func:`restitution`).
    ``scr`` (capacity, N_SCRATCH) and ``bw`` (N_BENDING_ROWS, capacity) are scratch.
    Returns FULL, before a step, when a fed particle might not fit, exactly like the
    reference kernel.
    """
    dt = c.dt
    lam = c.lam
    m = c.mass
    ground = fc.has_ground(forces)
    feeding = c.feeding > 0.0
    gap = int(c.touch_gap)
    midpoint = scheme == MIDPOINT
    split = scheme != EULER  # Strang splitting: half bending kicks around the stage
    alpha = 0.5 if midpoint else 1.0  # where the springs are evaluated: mid-step / end
    # chain length and sleep boundary of the last step: while they stay, the positions at
    # a step's start are the last step's end (positions change only in the stage), so the
    # bending geometry of its second kick and its final stretches still hold
    n_last = -1
    awake_last = -1
    for _ in range(nsteps):
        n = s.counts[C_N]
        t = s.acc[A_TIME]
        if feeding and n + 1 >= s.pos.shape[0]:
            return FULL
        v_feed = 0.0
        if feeding:
            v_feed = move_feed(s, c, t, dt)
        awake = 0  # sleep: None (no sleeping, compiled without it) or True
        if sleep is not None:
            awake = s.counts[C_ASLEEP]
        lo = max(awake - 1, 0)  # the awake part and its fixed end (the last sleeping one)
        # theta: 1/2 (midpoint) except at the ground (and everywhere for Euler)
        for i in range(lo, n):
            th = 0.5 if midpoint else 1.0
            ith = 2.0 if midpoint else 1.0
            kp = 0.5 if split else 1.0
            if split and ground and not (s.flags[i] & HELD_Y):
                y = s.pos[i, 1]
                if y < 0.0 or y + dt * s.vel[i, 1] < 0.0:
                    th = 1.0
                    ith = 1.0
                    kp = 1.0
            scr[i, _TH] = th
            scr[i, _ITH] = ith
            scr[i, _KP] = kp
        # 1. bending kick at (x, v)
        same_chain = n == n_last and awake == awake_last
        known = NOTHING
        if same_chain:  # the positions are the last step's end (the ledger's geometry)
            known = ANGLES if split else GEOMETRY
        d_bend, max_angle = _bending(s.pos, s.vel, n, forces, bw, awake, known)
        w_bound = _kick(s, bw, scr, n, dt, m, False, awake)
        # 2. implicit stage: one Newton step about the predictor; contact active set
        _build(s, scr, bw, awake, n, c, forces, dt, alpha, lam, same_chain)
        scr[lo, _CS] = 0.0  # the fixed end, if asleep, has no contact unknown
        for i in range(awake, n):
            active = 0.0
            if ground and not (s.flags[i] & HELD_Y) and scr[i, _YE] < 0.0:
                active = 1.0
            scr[i, _CS] = active
        # the twisted solve's middle row: the highest landed particle, which splits the
        # chain into the sheet on the ground and the hanging sheet (comparable lengths);
        # not the middle of lo..n-1, so that the elimination of the awake rows does not
        # depend on where the sleep boundary is (sleeping changes results only by the
        # stuck sheet's coupling, not by round-off amplified by the folding)
        k = min(max(s.counts[C_TOP_LANDED], lo), n - 1)
        first = lo
        last = n - 1
        for it in range(MAX_CONTACT_PASSES):
            _solve(scr, lo, k, n, min(first, k), max(last, k), dt, forces, s.vel)
            if not ground or it == MAX_CONTACT_PASSES - 1:
                break
            first, last = _contact_changes(s, scr, awake, n, dt, forces)
            if last < 0:
                break
        # 3.-4. friction, positions, ledger
        d_axial = 0.0
        d_part = fc.zero_particle_ledger(forces)
        d_num = 0.0
        d_fric = 0.0
        d_cont = 0.0
        err = 0.0  # work of the stage's conservative forces + change of their energy
        pgx = 0.0  # segment i-1: force on particle i-1 (spring part), dashpot tension
        pgy = 0.0
        ptd = 0.0
        pex = 0.0
        pey = 0.0
        pvbx = 0.0  # mean velocity, old and new position of particle i-1
        pvby = 0.0
        pox = 0.0
        poy = 0.0
        for i in range(lo, n):  # the fixed end (asleep) stays: w = 0, v = 0, no contact
            vx1 = s.vel[i, 0]
            vy1 = s.vel[i, 1]
            wx = scr[i, _WX]
            wy = scr[i, _WY]
            th = scr[i, _TH]
            ith = scr[i, _ITH]
            gsx = 0.0
            gsy = 0.0
            tdt = 0.0
            ex = 0.0
            ey = 0.0
            if i < n - 1:
                ex = scr[i, _EX]
                ey = scr[i, _EY]
                dwx = scr[i + 1, _WX] - wx
                dwy = scr[i + 1, _WY] - wy
                inv = 1.0 / scr[i, _LEN]
                k_along, kperp, c_along = fc.segment_stiffness(forces, inv)
                edw = ex * dwx + ey * dwy
                h = dt * alpha
                gsx = scr[i, _TS] * ex + h * (kperp * dwx + (k_along - kperp) * edw * ex)
                gsy = scr[i, _TS] * ey + h * (kperp * dwy + (k_along - kperp) * edw * ey)
                tdt = scr[i, _TD] + c_along * edw
            # the stage's force: segments, and the particle forces as the stage took them
            fx, fy, dissipative = fc.particle_force(
                forces, s.pos[i, 0], s.pos[i, 1], vx1, vy1, scr[i, _TX], scr[i, _TX + 1],
                gsx + tdt * ex - pgx - ptd * pex, gsy + tdt * ey - pgy - ptd * pey)
            fl = s.flags[i]
            f_n = 0.0
            if scr[i, _CS] == 1.0:
                f_n = fc.ground_stage_force(forces, scr[i, _YE] + dt * wy, vy1 + wy)
            if fl & HELD_Y:
                vyn = vy1
                dy = dt * vy1
                w_bound -= (fy + f_n) * vy1 * dt
            else:
                vyn = vy1 + wy * ith
                dy = dt * (vy1 + wy)  # where the stage put it (theta dv = w)
                if f_n > 0.0 and s.pos[i, 1] >= 0.0 and vy1 < 0.0:
                    # an impact: the particle started the step above the ground and the
                    # unresolved contact has brought it down to it; it leaves with the
                    # rebound -e v1 of the reference's spring-dashpot law (restitution e,
                    # an impulse of the contact at the end of the step)
                    v_out = -restitution * vy1
                    if vyn < v_out:
                        f_n += m * (v_out - vyn) / dt
                        vyn = v_out
                d_num += lam * m * vy1 * 0.5 * (vy1 + vyn)
            if fl & HELD_X:
                vxn = vx1
                w_bound -= fx * vx1 * dt
            else:
                vxn = vx1 + wx * ith
                if f_n > 0.0:
                    ff = fc.friction_force(forces, f_n, vxn, m, dt)
                    vxn += ff / m * dt
                    d_fric -= ff * 0.5 * (vx1 + vxn) * dt
                d_num += lam * m * vx1 * 0.5 * (vx1 + vxn)
            vbx = 0.5 * (vx1 + vxn)
            vby = 0.5 * (vy1 + vyn)
            ox = s.pos[i, 0]
            oy = s.pos[i, 1]
            nx = ox + dt * (vx1 + th * (vxn - vx1))
            ny = oy + dy
            s.pos[i, 0] = nx
            s.pos[i, 1] = ny
            s.vel[i, 0] = vxn
            s.vel[i, 1] = vyn
            # the conservative particle forces: work + energy change; the others' work
            err += fc.particle_work_error(forces, dt, vbx, vby, nx - ox, ny - oy)
            d_part = fc.ledger_add(d_part, fc.particle_work(forces, dissipative, vbx, vby, dt))
            if ground:
                # the contact (spring and dashpot, unresolved in time) as one element: what
                # it dissipates is minus its work minus the change of its energy
                d_cont -= f_n * vby * dt
                d_cont -= fc.ground_spring_energy(forces, ny)
                d_cont += fc.ground_spring_energy(forces, oy)
            if i > lo:
                # segment i-1: spring work + energy change, dashpot dissipation
                err += (pgx * (pvbx - vbx) + pgy * (pvby - vby)) * dt
                d_axial += ptd * (pex * (vbx - pvbx) + pey * (vby - pvby)) * dt
                if same_chain:  # the last step's end is this step's start
                    length_old = scr[i - 1, _LEND]
                else:
                    length_old = math.sqrt((ox - pox) ** 2 + (oy - poy) ** 2)
                # segment i-1 at the end of the step: its stretch, and its geometry for
                # the bending at the new positions (`axial.segment`'s numbers)
                dx = nx - s.pos[i - 1, 0]
                dy = ny - s.pos[i - 1, 1]
                length = math.sqrt(dx * dx + dy * dy)
                inv = 1.0 / length
                bw[_B_EX, i - 1] = dx * inv
                bw[_B_EY, i - 1] = dy * inv
                bw[_B_INV, i - 1] = inv
                scr[i - 1, _LEND] = length
                err += fc.segment_energy_change(forces, length_old, length)
            if ground and (ny < 0.0 or f_n > 0.0) and not (s.flags[i] & LANDED):
                log_landing(s, i, t + dt, gap)
            pgx = gsx
            pgy = gsy
            ptd = tdt
            pex = ex
            pey = ey
            pvbx = vbx
            pvby = vby
            pox = ox
            poy = oy
        # 5. second bending kick (midpoint: velocity Verlet)
        if split:
            d_bend2, _ = _bending(s.pos, s.vel, n, forces, bw, awake, GEOMETRY)
            w_bound += _kick(s, bw, scr, n, dt, m, True, awake)
            d_bend = fc.ledger_mean(d_bend, d_bend2)
        fc.book_segments(s, forces, fc.segment_ledger_of(forces, d_axial), 1.0)
        fc.book_hinges(s, forces, d_bend, dt)
        book(s, max_angle, d_num - err, w_bound)
        fc.book_friction(s, forces, (d_fric,), 1.0)
        fc.book_ground(s, forces, (d_cont,), 1.0)
        fc.book_particles(s, forces, d_part, 1.0)
        n_last = n
        awake_last = awake
        finish_step(s, c, forces, t, v_feed, sleep)
    return OK


restitution = contact.restitution_of  # the rebound of an impact (kept under its old name)


class _ImplicitBase(Method):
    scheme = EULER

    @classmethod
    def advance(cls, state, c, model: Model, nsteps: int) -> int:
        unsupported = [m.__name__ for m in model.modules
                       if m.ACTS_ON == "pair" or getattr(m, "HISTORY_ROWS", 0)]
        if unsupported:  # the stage evaluates segments twice a step and has no pair stage
            raise ValueError(f"{cls.name} does not take pair terms or modules with history "
                             f"yet ({', '.join(unsupported)}): use method = \"reference\"")
        cap = len(state.pos)
        k = model.constants(contact)
        e = contact.restitution(k) if k is not None else 1.0
        return kernel_for(advance, model)(state, c, model.forces, nsteps, cls.scheme, e,
                       np.empty((cap, N_SCRATCH)), np.empty((N_BENDING_ROWS, cap)), sleep_arg(c))


class ImplicitEuler(_ImplicitBase):
    """``method = "implicit-euler"``: linearly implicit Euler (stiff) + symplectic Euler (bending)."""

    name = "implicit-euler"
    order = 1
    scheme = EULER


class ImplicitVerlet(_ImplicitBase):
    """``method = "implicit-verlet"``: linearly implicit Euler (stiff) in a Strang splitting
    with velocity-Verlet bending kicks."""

    name = "implicit-verlet"
    order = 1
    scheme = VERLET


class ImplicitMidpoint(_ImplicitBase):
    """``method = "implicit-midpoint"``: implicit midpoint (stiff) in a Strang splitting with
    velocity-Verlet bending; energy conserving without dampers."""

    name = "implicit-midpoint"
    order = 2
    scheme = MIDPOINT
