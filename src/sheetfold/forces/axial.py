"""Axial Kelvin-Voigt elements between neighbouring particles (Eqs. 1-2).

Segment j joins particles j and j+1.  Energy ``k_a (l_j - a0)^2 / 2``; the dashpot
``c_a`` acts on the stretching rate ``(v_{j+1} - v_j) . e_j`` and dissipates
``c_a rate^2``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def add_forces(pos, vel, n, a0, k_a, c_a, seg, force):
    """Add axial spring and dashpot forces to ``force``; fill ``seg[j] = (ex, ey, 1/l)``.

    Returns the power dissipated by the dashpots (>= 0).  ``seg`` is reused by the
    bending term so each segment length is computed once per step.
    """
    power = 0.0
    for j in range(n - 1):
        dx = pos[j + 1, 0] - pos[j, 0]
        dy = pos[j + 1, 1] - pos[j, 1]
        length = math.sqrt(dx * dx + dy * dy)
        inv = 1.0 / length
        ex = dx * inv
        ey = dy * inv
        seg[j, 0] = ex
        seg[j, 1] = ey
        seg[j, 2] = inv
        rate = (vel[j + 1, 0] - vel[j, 0]) * ex + (vel[j + 1, 1] - vel[j, 1]) * ey
        tension = k_a * (length - a0) + c_a * rate
        power += c_a * rate * rate
        fx = tension * ex
        fy = tension * ey
        force[j, 0] += fx
        force[j, 1] += fy
        force[j + 1, 0] -= fx
        force[j + 1, 1] -= fy
    return power


@njit(cache=True, error_model="numpy")
def energy(pos, n, a0, k_a):
    total = 0.0
    for j in range(n - 1):
        dx = pos[j + 1, 0] - pos[j, 0]
        dy = pos[j + 1, 1] - pos[j, 1]
        stretch = math.sqrt(dx * dx + dy * dy) - a0
        total += 0.5 * k_a * stretch * stretch
    return total


def strains(pos: np.ndarray, a0: float) -> np.ndarray:
    """Axial strain of each segment, (l_j - a0) / a0."""
    return np.linalg.norm(np.diff(pos, axis=0), axis=1) / a0 - 1.0
