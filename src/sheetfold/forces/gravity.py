"""Gravity: a uniform force -m g along y, potential m g y."""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def energy(pos, n, mass, g):
    total = 0.0
    for i in range(n):
        total += mass * g * pos[i, 1]
    return total
