"""Elastic and viscous bending at each interior particle (Eqs. 3-5).

The signed turning angle at particle i is ``theta_i = atan2(t1 x t2, t1 . t2)`` with
``t1 = r_i - r_{i-1}`` and ``t2 = r_{i+1} - r_i``; the paper's bending angle is
``gamma_i = pi - |theta_i|``.  Signed, so the sheet bends both ways.

Energy ``k_b theta^2 / (2 a0)`` (the discrete form of EI kappa^2 / 2 with kappa = theta/a0)
and Rayleigh function ``c_b theta_dot^2 / 2`` with ``c_b = mu w h^3 / (12 a0)``.

Two forms (``bending_form``):

* ``gradient``: forces are exactly ``-dE/dr`` and ``-dR/dv``; the force on the outer
  particles is perpendicular to their arm with magnitude ``k_b theta / (a0 l_arm)``.
  Conservative, zero net force and torque.
* ``paper``: Eq. 3 literally, both outer forces have magnitude
  ``k_b theta / (a0^2 (1 + eps_i))`` with eps_i the strain of segment (i, i+1), and Eq. 5
  uses the lever a0.  Equal to the gradient form for unstretched segments; otherwise
  neither conservative nor torque free (by O(strain)).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def _atan_unit(z):
    """atan(z) for |z| <= 1: odd degree-17 polynomial, Abramowitz & Stegun 4.4.49 (|err| <= 2e-8).

    Evaluated in Estrin's scheme (powers z^2, z^4, z^8 in parallel): half the latency of
    Horner's rule, which is what limits the bending loop.
    """
    z2 = z * z
    z4 = z2 * z2
    z8 = z4 * z4
    low = (1.0 - 0.3333314528 * z2) + z4 * (0.1999355085 - 0.1420889944 * z2)
    high = ((0.1065626393 - 0.0752896400 * z2) + z4 * (0.0429096138 - 0.0161657367 * z2)
            + z8 * 0.0028662257)
    return z * (low + z8 * high)


@njit(cache=True, error_model="numpy", inline="always")
def angle(sin_theta, cos_theta):
    """The angle theta in [-pi, pi] from its sine and cosine (a unit vector).

    Half-angle form theta = 2 atan(z), z = sin / (1 + cos) = tan(theta / 2), with
    atan(z) = sign(z) pi/2 - atan(1/z) for |z| > 1 (bends beyond 90 deg); 1/z is taken as
    (1 + cos) / sin, so either way it costs one division (the bending loop's bottleneck).
    Written with selects only, so the compiler can vectorise the bending loop; agrees with
    math.atan2 to 4e-8 rad (tested), several times cheaper.
    """
    den = 1.0 + cos_theta
    big = abs(sin_theta) > abs(den)  # |z| > 1
    r = den / sin_theta if big else sin_theta / den  # 1/z or z: the same sign as z
    a = _atan_unit(r)
    if big:
        a = math.copysign(0.5 * math.pi, r) - a
    return 2.0 * a


@njit(cache=True, error_model="numpy")
def turning_angle(t1x, t1y, t2x, t2y):
    """Signed turning angle from segment t1 to segment t2 (any lengths)."""
    inv = 1.0 / math.sqrt((t1x * t1x + t1y * t1y) * (t2x * t2x + t2y * t2y))
    return angle((t1x * t2y - t1y * t2x) * inv, (t1x * t2x + t1y * t2y) * inv)


@njit(cache=True, error_model="numpy", inline="always")
def unit_angle(e1x, e1y, e2x, e2y):
    """Signed turning angle between two unit vectors."""
    return angle(e1x * e2y - e1y * e2x, e1x * e2x + e1y * e2y)


@njit(cache=True, error_model="numpy", inline="always")
def element(vel, i, e1x, e1y, inv_l1, e2x, e2y, inv_l2, inv_a0, k_b, c_b, paper_form):
    """Bending element at interior particle i from its two segments (unit vector, 1/l).

    Returns (s1, s2, power, |theta|).  The element pushes particle i-1 with
    ``s1 (e1_y, -e1_x)`` and particle i+1 with ``s2 (e2_y, -e2_x)`` (perpendicular to
    the arms), particle i with minus their sum; ``s = moment / lever`` is the shear the
    element puts into each of its segments.  ``power`` is dissipated by viscous bending.
    """
    return element_at(unit_angle(e1x, e1y, e2x, e2y), vel, i, e1x, e1y, inv_l1, e2x, e2y,
                      inv_l2, inv_a0, k_b, c_b, paper_form)


@njit(cache=True, error_model="numpy", inline="always")
def element_at(theta, vel, i, e1x, e1y, inv_l1, e2x, e2y, inv_l2, inv_a0, k_b, c_b,
               paper_form):
    """:func:`element` with its angle theta given (an integrator that keeps the angles of
    a configuration it evaluates twice)."""
    # d theta / d r_{i-1} = perp(e1) / l1,  d theta / d r_{i+1} = perp(e2) / l2,
    # perp(e) = (-e_y, e_x);  w1, w2: normal relative velocities of the two arms.
    w1 = -e1y * (vel[i - 1, 0] - vel[i, 0]) + e1x * (vel[i - 1, 1] - vel[i, 1])
    w2 = -e2y * (vel[i + 1, 0] - vel[i, 0]) + e2x * (vel[i + 1, 1] - vel[i, 1])
    theta_dot = w1 * inv_l1 + w2 * inv_l2
    if paper_form:
        # Eq. 3: both levers a0 (1 + eps_i) = l2;  Eq. 5: both levers a0.
        s1 = k_b * theta * inv_a0 * inv_l2 + c_b * theta_dot * inv_a0
        return s1, s1, c_b * theta_dot * inv_a0 * (w1 + w2), abs(theta)
    moment = k_b * theta * inv_a0 + c_b * theta_dot
    return moment * inv_l1, moment * inv_l2, c_b * theta_dot * theta_dot, abs(theta)


@njit(cache=True, error_model="numpy")
def energy(pos, n, a0, k_b):
    total = 0.0
    for i in range(1, n - 1):
        theta = turning_angle(pos[i, 0] - pos[i - 1, 0], pos[i, 1] - pos[i - 1, 1],
                              pos[i + 1, 0] - pos[i, 0], pos[i + 1, 1] - pos[i, 1])
        total += 0.5 * k_b * theta * theta / a0
    return total
