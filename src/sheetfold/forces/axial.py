"""Axial Kelvin-Voigt elements between neighbouring particles (Eqs. 1-2).

Segment j joins particles j and j+1.  Energy ``k_a (l_j - a0)^2 / 2``; the dashpot
``c_a`` acts on the stretching rate ``(v_{j+1} - v_j) . e_j`` and dissipates
``c_a rate^2``.  The tension T_j pulls particle j towards j+1 (force +T_j e_j) and j+1
back (-T_j e_j); the integrator adds it to the segment's resultant force.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def segment(pos, vel, j, a0, k_a, c_a):
    """Segment j: unit vector (ex, ey), 1/l, tension (spring + dashpot), dashpot power.

    The force on particle j is ``+tension * e``, on particle j+1 ``-tension * e``.
    """
    dx = pos[j + 1, 0] - pos[j, 0]
    dy = pos[j + 1, 1] - pos[j, 1]
    length = math.sqrt(dx * dx + dy * dy)
    inv = 1.0 / length
    ex = dx * inv
    ey = dy * inv
    rate = (vel[j + 1, 0] - vel[j, 0]) * ex + (vel[j + 1, 1] - vel[j, 1]) * ey
    return ex, ey, inv, k_a * (length - a0) + c_a * rate, c_a * rate * rate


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
