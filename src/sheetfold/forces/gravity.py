"""Gravity: a uniform force m (g_x, -g) on each particle, potential m (g y - g_x x).

g_x is zero except to tilt gravity (equivalently, incline the ground) in tests.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def energy(pos, n, mass, g_x, g):
    total = 0.0
    for i in range(n):
        total += mass * (g * pos[i, 1] - g_x * pos[i, 0])
    return total
