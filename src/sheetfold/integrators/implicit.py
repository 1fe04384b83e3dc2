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

import functools
import math

import numpy as np
from numba import njit

from ..forces import axial, bending, contact
from ..params import Derived, stability_limit
from ..state import (A_TIME, C_ASLEEP, C_N, C_TOP_LANDED, FULL, HELD_X, HELD_Y, LANDED, OK,
                     P_A0, P_BENDING_PAPER, P_CA, P_CB, P_CN, P_DT, P_FEED, P_FRICTION_MODEL,
                     P_G, P_GROUND, P_GX, P_KA, P_KB, P_KC, P_LAMBDA, P_MASS, P_MU_F,
                     P_TOUCH_GAP)
from .semi_implicit import _log_landing, book, finish_step, move_feed, sleep_arg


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
N_SCRATCH = 33


# what the bending scratch holds for the current positions (:func:`_bending`)
NOTHING, GEOMETRY, ANGLES = 0, 1, 2

# rows of the bending scratch (quantity-major: each loop streams contiguous rows)
_B_EX, _B_EY, _B_INV, _B_LOW, _B_HIGH, _B_THETA = range(6)
N_BENDING_ROWS = 6


@njit(cache=True, error_model="numpy", inline="always")
def _bending(pos, vel, n, p, bw, awake, known):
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
    Returns (bending damping power, largest |theta|).
    """
    a0 = p[P_A0]
    inv_a0 = 1.0 / a0
    k_b, c_b = p[P_KB], p[P_CB]
    paper_form = p[P_BENDING_PAPER] > 0.0
    for j in range(max(awake - 2, 0) if known == NOTHING else n - 1, n - 1):
        ex, ey, inv, _, _ = axial.segment(pos, vel, j, a0, 0.0, 0.0)
        bw[_B_EX, j] = ex
        bw[_B_EY, j] = ey
        bw[_B_INV, j] = inv
    bw[_B_LOW, 0] = 0.0
    bw[_B_HIGH, 0] = 0.0
    bw[_B_LOW, n - 1] = 0.0
    bw[_B_HIGH, n - 1] = 0.0
    d_bend = 0.0
    max_angle = 0.0
    for j in range(max(awake - 1, 1), n - 1):
        if known == ANGLES:
            theta = bw[_B_THETA, j]
        else:
            theta = bending.unit_angle(bw[_B_EX, j - 1], bw[_B_EY, j - 1], bw[_B_EX, j],
                                       bw[_B_EY, j])
            bw[_B_THETA, j] = theta
        s1, s2, pw, ang = bending.element_at(theta, vel, j, bw[_B_EX, j - 1],
                                             bw[_B_EY, j - 1], bw[_B_INV, j - 1], bw[_B_EX, j],
                                             bw[_B_EY, j], bw[_B_INV, j], inv_a0, k_b, c_b,
                                             paper_form)
        bw[_B_LOW, j] = s1
        bw[_B_HIGH, j] = s2
        d_bend += pw
        max_angle = max(max_angle, ang)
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


@njit(cache=True, error_model="numpy", inline="always")
def _build(s, scr, awake, n, p, dt, alpha, lam, same_chain):
    """The implicit stage's block-tridiagonal system (without the contact terms), rows lo..

    Row i: (m / theta_i) w_i + sum_j G_j (w_i - w_other) = dt F(x + alpha dt v1, v1)
    - lambda m v1_i, with G_j = dt (dt alpha K_j + C_j) at the predictor; held components
    become identity rows and columns, and so does row lo when it is the last sleeping
    particle (lo = awake - 1), the fixed end of the awake part.
    """
    lo = max(awake - 1, 0)
    a0 = p[P_A0]
    k_a = p[P_KA]
    c_a = p[P_CA]
    m = p[P_MASS]
    gx = dt * m * p[P_GX]
    gy = -dt * m * p[P_G]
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
        scr[i, _BX] = gx - lam * m * vel[i, 0]
        scr[i, _BY] = gy - lam * m * vel[i, 1]
    pe = scr[:, _PX:_PY + 1]
    for j in range(lo, n - 1):
        ex, ey, inv, tension, _ = axial.segment(pe, vel, j, a0, k_a, c_a)
        length = 1.0 / inv
        ts = k_a * (length - a0)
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
            ts = k_a * (l_bar - a0) * length / l_bar
            length = l_bar
        scr[j, _EX] = ex
        scr[j, _EY] = ey
        scr[j, _LEN] = length
        scr[j, _TS] = ts
        scr[j, _TD] = td
        kperp = k_a * (1.0 - a0 * inv)
        if kperp < 0.0:
            kperp = 0.0  # compressed: drop the negative geometric stiffness (quasi-Newton)
        g_i = dt * dt * alpha * kperp
        g_e = dt * (dt * alpha * (k_a - kperp) + c_a)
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


@njit(cache=True, error_model="numpy", inline="always")
def _solve(scr, lo, k, n, lo_from, hi_from, dt, k_c, c_n, vel):
    """Twisted block Thomas on rows lo..n-1: eliminate up from row lo and down from row
    n-1 towards row k (the two chains of dependent divisions run side by side), solve row
    k, back-substitute out from it.  Rows lo_from..k-1 and hi_from..k+1 are (re-)eliminated,
    the others are kept (the contact's active set changed only there).

    Active contacts (scratch _CS == 1) add dt (dt k_c + c_n) and their force at the
    predictor, dt (-k_c (y + dt v1_y) - c_n v1_y), to their y row.
    """
    contact_diag = dt * (dt * k_c + c_n)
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
                ry += dt * (-k_c * scr[i, _YE] - c_n * vel[i, 1])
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


@njit(cache=True, error_model="numpy", inline="always")
def _contact_force(y_end, vy_end, k_c, c_n):
    """Normal force of an active contact at the end of the step: k_c (-y) - c_n v_y.

    For y_end < 0 this is `contact.normal_force` before its clamp (tested).  Unlike the
    reference, an active contact keeps its dashpot when y_end >= 0: a particle landing
    within the step ends with y_end ~ c_n |v_y| / k_c ~ 1e-10 m *above* the ground (the
    dashpot stopped it), and with the reference's switch (no force for y >= 0) the
    end-of-step equations would have no solution.  The active set keeps f_n >= 0.
    """
    return -k_c * y_end - c_n * vy_end


@njit(cache=True, error_model="numpy", inline="always")
def _contact_changes(s, scr, awake, n, dt, k_c, c_n):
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
            if _contact_force(y_end, vy, k_c, c_n) <= 0.0:  # the ground would pull: release
                scr[i, _CS] = 2.0
                first = min(first, i)
                last = i
        elif y_end < 0.0:
            scr[i, _CS] = 1.0
            first = min(first, i)
            last = i
    return first, last


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def advance(s, p, nsteps, scheme, restitution, scr, bw, sleep=None):
    """Advance ``s`` by ``nsteps`` steps of the implicit scheme (EULER or MIDPOINT).

    ``restitution``: the rebound of an impact (:func:`restitution`).
    ``scr`` (capacity, N_SCRATCH) and ``bw`` (N_BENDING_ROWS, capacity) are scratch.
    Returns FULL, before a step, when a fed particle might not fit, exactly like the
    reference kernel.
    """
    dt = p[P_DT]
    lam = p[P_LAMBDA]
    m = p[P_MASS]
    a0 = p[P_A0]
    k_a = p[P_KA]
    c_a = p[P_CA]
    k_c = p[P_KC]
    c_n = p[P_CN]
    mu_f = p[P_MU_F]
    g = p[P_G]
    g_x = p[P_GX]
    model = int(p[P_FRICTION_MODEL])
    ground = p[P_GROUND] > 0.0
    feeding = p[P_FEED] > 0.0
    gap = int(p[P_TOUCH_GAP])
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
            v_feed = move_feed(s, p, t, dt)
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
        d_bend, max_angle = _bending(s.pos, s.vel, n, p, bw, awake, known)
        w_bound = _kick(s, bw, scr, n, dt, m, False, awake)
        # 2. implicit stage: one Newton step about the predictor; contact active set
        _build(s, scr, awake, n, p, dt, alpha, lam, same_chain)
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
            _solve(scr, lo, k, n, min(first, k), max(last, k), dt, k_c, c_n, s.vel)
            if not ground or it == MAX_CONTACT_PASSES - 1:
                break
            first, last = _contact_changes(s, scr, awake, n, dt, k_c, c_n)
            if last < 0:
                break
        # 3.-4. friction, positions, ledger
        d_axial = 0.0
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
                kperp = k_a * (1.0 - a0 * inv)
                if kperp < 0.0:
                    kperp = 0.0
                edw = ex * dwx + ey * dwy
                h = dt * alpha
                gsx = scr[i, _TS] * ex + h * (kperp * dwx + (k_a - kperp) * edw * ex)
                gsy = scr[i, _TS] * ey + h * (kperp * dwy + (k_a - kperp) * edw * ey)
                tdt = scr[i, _TD] + c_a * edw
            fx = gsx + tdt * ex - pgx - ptd * pex + m * g_x
            fy = gsy + tdt * ey - pgy - ptd * pey - m * g
            fl = s.flags[i]
            f_n = 0.0
            if scr[i, _CS] == 1.0:
                f_n = _contact_force(scr[i, _YE] + dt * wy, vy1 + wy, k_c, c_n)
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
                    ff = contact.friction_force(f_n, vxn, m, dt, mu_f, model)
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
            # gravity and the contact spring: work + energy change
            err += m * (g_x * vbx - g * vby) * dt + m * (g * (ny - oy) - g_x * (nx - ox))
            if ground:
                # the contact (spring and dashpot, unresolved in time) as one element: what
                # it dissipates is minus its work minus the change of its energy
                d_cont -= f_n * vby * dt
                if ny < 0.0:
                    d_cont -= 0.5 * k_c * ny * ny
                if oy < 0.0:
                    d_cont += 0.5 * k_c * oy * oy
            if i > lo:
                # segment i-1: spring work + energy change, dashpot dissipation
                err += (pgx * (pvbx - vbx) + pgy * (pvby - vby)) * dt
                d_axial += ptd * (pex * (vbx - pvbx) + pey * (vby - pvby)) * dt
                if same_chain:  # the last step's end is this step's start
                    stretch_old = scr[i - 1, _LEND] - a0
                else:
                    stretch_old = math.sqrt((ox - pox) ** 2 + (oy - poy) ** 2) - a0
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
                stretch_new = length - a0
                err += 0.5 * k_a * (stretch_new * stretch_new - stretch_old * stretch_old)
            if ground and (ny < 0.0 or f_n > 0.0) and not (s.flags[i] & LANDED):
                _log_landing(s, i, t + dt, gap)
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
            d_bend2, _ = _bending(s.pos, s.vel, n, p, bw, awake, GEOMETRY)
            w_bound += _kick(s, bw, scr, n, dt, m, True, awake)
            d_bend = 0.5 * (d_bend + d_bend2)
        book(s, d_axial, d_bend * dt, max_angle, d_num - err, d_fric, d_cont, w_bound)
        n_last = n
        awake_last = awake
        finish_step(s, p, t, v_feed, sleep)
    return OK


@functools.lru_cache(maxsize=64)
def restitution(zeta: float) -> float:
    """Coefficient of restitution of the reference contact: a linear spring-dashpot with
    damping ratio zeta whose force is clamped at zero (the ground never pulls).

    Impact at speed u from y = 0: y(t) solves y'' + 2 zeta w y' + w^2 y = 0; contact ends
    when the force -k y - c y' first reaches zero (or y returns to 0); e = y'(end) / u.
    zeta = 0: 1 (elastic); zeta = 1: exp(-2) = 0.135; independent of k_c and m.
    """
    if zeta <= 0.0:
        return 1.0
    w = 1.0  # e does not depend on the frequency: time in units of 1/w

    def state(t):
        if zeta < 1.0:
            wd = w * math.sqrt(1.0 - zeta * zeta)
            y = -math.exp(-zeta * w * t) * math.sin(wd * t) / wd
            v = -math.exp(-zeta * w * t) * (math.cos(wd * t) - zeta * w / wd * math.sin(wd * t))
        elif zeta == 1.0:
            y = -t * math.exp(-w * t)
            v = -(1.0 - w * t) * math.exp(-w * t)
        else:
            r = w * math.sqrt(zeta * zeta - 1.0)
            a1, a2 = -zeta * w + r, -zeta * w - r
            y = -(math.exp(a1 * t) - math.exp(a2 * t)) / (a1 - a2)
            v = -(a1 * math.exp(a1 * t) - a2 * math.exp(a2 * t)) / (a1 - a2)
        return y, v

    def force(t):  # per unit mass, with w = 1
        y, v = state(t)
        return -y - 2.0 * zeta * v

    # the force starts at 2 zeta u > 0; find its first zero (before y returns to 0)
    t, step = 0.0, 1e-3
    while force(t + step) > 0.0 and state(t + step)[0] < 0.0:
        t += step
    lo, hi = t, t + step
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if force(mid) > 0.0 and state(mid)[0] < 0.0:
            lo = mid
        else:
            hi = mid
    return max(0.0, state(hi)[1])


class _ImplicitBase:
    scheme = EULER
    #: dt = auto: this fraction of the explicit bending kicks' stability limit ...
    BENDING_FRACTION = 1.0 / 16.0
    #: ... and at most a0 / (FEED_STEPS V0): FEED_STEPS steps per inserted particle.
    FEED_STEPS = 40

    @staticmethod
    def bending_limit(d: Derived) -> float:
        """Stability limit of the explicit bending kicks: K dt^2 + 2 C dt <= 4 m on the
        transverse zig-zag (K = 16 k_b / a0^3, C = 16 c_b / a0^2)."""
        a0 = d.spacing_lc * d.gravitobending_length
        c_b = d.axial_damping / d.axial_stiffness * d.bending_stiffness / a0
        return stability_limit(d.particle_mass, 16.0 * d.bending_stiffness / a0**3,
                               16.0 * c_b / a0**2)

    @staticmethod
    def feed_limit(d: Derived) -> float:
        """a0 / V0: the feed inserts at most one particle per step."""
        a0 = d.spacing_lc * d.gravitobending_length
        # g from l_c^3 = k_b / (m/a0 g);  V0 = Fr sqrt(g H)
        g = d.bending_stiffness / (d.particle_mass / a0 * d.gravitobending_length**3)
        v0 = d.froude * math.sqrt(g * d.height_lc * d.gravitobending_length)
        return a0 / v0 if v0 > 0 else math.inf

    @classmethod
    def auto_dt(cls, derived: Derived) -> float:
        return min(cls.BENDING_FRACTION * cls.bending_limit(derived),
                   cls.feed_limit(derived) / cls.FEED_STEPS)

    #: Largest dt accepted, as a fraction of the bending kicks' stability limit: with the
    #: ground, the one-step linearisation of the stage is less forgiving than the kicks (the
    #: fed dynamic case goes unstable at 0.94 of it and creates energy at 1/2; measured).
    MAX_FRACTION = 1.0 / 4.0

    @classmethod
    def max_dt(cls, derived: Derived) -> tuple[float, str]:
        bend = cls.MAX_FRACTION * cls.bending_limit(derived)
        feed = cls.feed_limit(derived)
        if bend <= feed:
            return bend, (f"{cls.MAX_FRACTION:g} x the stability limit of {cls.name}'s explicit "
                          "bending kicks (transverse zig-zag mode), the margin its implicit "
                          "stage needs at the ground (measured, docs/methods.md)")
        return feed, "the feed inserts at most one particle per step: V0 dt <= a0"

    @classmethod
    def advance(cls, state, p, nsteps: int) -> int:
        cap = len(state.pos)
        e = restitution(p[P_CN] / (2.0 * math.sqrt(p[P_KC] * p[P_MASS])))
        return advance(state, p, nsteps, cls.scheme, e, np.empty((cap, N_SCRATCH)),
                       np.empty((N_BENDING_ROWS, cap)), sleep_arg(p))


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
    #: Largest dt accepted, as a fraction of the bending kicks' limit: where the midpoint
    #: particles meet the backward-Euler ones at the ground, a hard impact (a strip standing
    #: on the ground, its top set moving at 1 m/s) goes unstable above ~1/8 of it (measured,
    #: bench/pyelastica_compare.py set-up: stable at 4e-5 s, unstable at 8e-5 s, a0 = 4 mm).
    MAX_FRACTION = 1.0 / 8.0
