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


_HALF_PI = 0.5 * math.pi


@njit(cache=True, error_model="numpy")
def fast_atan2(y, x):
    """atan2 to ~1e-8 rad, about 5x cheaper than libm's (the bending loop's hot spot).

    Octant reduction to z in [0, 1] and the odd degree-17 polynomial of Abramowitz &
    Stegun 4.4.49 (|error| <= 2e-8); tests check it against math.atan2.
    """
    ax = abs(x)
    ay = abs(y)
    if ax >= ay:
        if ax == 0.0:
            return 0.0
        z = ay / ax
        swap = False
    else:
        z = ax / ay
        swap = True
    z2 = z * z
    a = z * (1.0 + z2 * (-0.3333314528 + z2 * (0.1999355085 + z2 * (-0.1420889944 + z2 * (
        0.1065626393 + z2 * (-0.0752896400 + z2 * (0.0429096138 + z2 * (
            -0.0161657367 + z2 * 0.0028662257))))))))
    if swap:
        a = _HALF_PI - a
    if x < 0.0:
        a = math.pi - a
    if y < 0.0:
        a = -a
    return a


@njit(cache=True, error_model="numpy")
def turning_angle(t1x, t1y, t2x, t2y):
    return fast_atan2(t1x * t2y - t1y * t2x, t1x * t2x + t1y * t2y)


@njit(cache=True, error_model="numpy")
def add_forces(vel, n, a0, k_b, c_b, paper_form, seg, force):
    """Add bending forces using the segment table ``seg`` (e_x, e_y, 1/l) of the axial pass.

    Returns (power dissipated by the viscous bending forces, largest |theta|).
    """
    power = 0.0
    max_angle = 0.0
    inv_a0 = 1.0 / a0
    for i in range(1, n - 1):
        e1x = seg[i - 1, 0]
        e1y = seg[i - 1, 1]
        inv_l1 = seg[i - 1, 2]
        e2x = seg[i, 0]
        e2y = seg[i, 1]
        inv_l2 = seg[i, 2]
        theta = fast_atan2(e1x * e2y - e1y * e2x, e1x * e2x + e1y * e2y)
        if abs(theta) > max_angle:
            max_angle = abs(theta)
        # d theta / d r_{i-1} = perp(e1) / l1,  d theta / d r_{i+1} = perp(e2) / l2,
        # perp(e) = (-e_y, e_x);  w1, w2: normal relative velocities of the two arms.
        w1 = -e1y * (vel[i - 1, 0] - vel[i, 0]) + e1x * (vel[i - 1, 1] - vel[i, 1])
        w2 = -e2y * (vel[i + 1, 0] - vel[i, 0]) + e2x * (vel[i + 1, 1] - vel[i, 1])
        theta_dot = w1 * inv_l1 + w2 * inv_l2
        if paper_form:
            # Eq. 3: both levers a0 (1 + eps_i) = l2;  Eq. 5: both levers a0.
            s1 = k_b * theta * inv_a0 * inv_l2 + c_b * theta_dot * inv_a0
            s2 = s1
            pv = c_b * theta_dot * inv_a0 * (w1 + w2)
        else:
            moment = k_b * theta * inv_a0 + c_b * theta_dot
            s1 = moment * inv_l1
            s2 = moment * inv_l2
            pv = c_b * theta_dot * theta_dot
        f1x = s1 * e1y
        f1y = -s1 * e1x
        f2x = s2 * e2y
        f2y = -s2 * e2x
        power += pv
        force[i - 1, 0] += f1x
        force[i - 1, 1] += f1y
        force[i + 1, 0] += f2x
        force[i + 1, 1] += f2y
        force[i, 0] -= f1x + f2x
        force[i, 1] -= f1y + f2y
    return power, max_angle


@njit(cache=True, error_model="numpy")
def energy(pos, n, a0, k_b):
    total = 0.0
    for i in range(1, n - 1):
        theta = turning_angle(pos[i, 0] - pos[i - 1, 0], pos[i, 1] - pos[i - 1, 1],
                              pos[i + 1, 0] - pos[i, 0], pos[i + 1, 1] - pos[i, 1])
        total += 0.5 * k_b * theta * theta / a0
    return total
