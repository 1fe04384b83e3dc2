"""Gravity: a uniform force m (g_x, -g) on each particle, potential m (g y - g_x x).  Acts on
particles; conservative (no ledger entry, its energy is stored).

g_x is zero except to tilt gravity (equivalently, incline the ground) in tests.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

ACTS_ON = "particle"
STORED = "gravitational"
LEDGER: tuple[str, ...] = ()
DISSIPATIVE = False


class Constants(NamedTuple):
    mass: float  #: particle mass m [kg]
    g: float  #: downward gravity [m/s^2]
    g_x: float  #: gravity along +x [m/s^2]
    weight: float  #: m g [N]
    pull: float  #: m g_x [N]


def constants(setup) -> Constants | None:
    if not setup.gravity:
        return None
    g = setup.sheet.gravity
    m = setup.sheet.density * setup.sheet.area * setup.spacing
    g_y, g_x = g * math.cos(setup.gravity_angle), g * math.sin(setup.gravity_angle)
    return Constants(m, g_y, g_x, m * g_y, m * g_x)


def modes(k: Constants, setup) -> list[tuple[str, str, float, float]]:
    return []  # a constant force: no stiffness, no damping


@njit(cache=True, error_model="numpy", inline="always")
def force(k, x, y, vx, vy, tx, ty):
    """The particle's weight (x, y components)."""
    return k.pull, -k.weight


@njit(cache=True, error_model="numpy", inline="always")
def impulse(k, dt, x, y, vx, vy, tx, ty):
    """The weight's impulse over dt (the implicit stage's right-hand side)."""
    return dt * k.mass * k.g_x, -dt * k.mass * k.g


@njit(cache=True, error_model="numpy", inline="always")
def work_error(k, dt, vbx, vby, dx, dy):
    """Work of the weight over a step with mean velocity (vbx, vby) plus the change of its
    potential over the displacement (dx, dy): zero when the step is consistent."""
    return k.mass * (k.g_x * vbx - k.g * vby) * dt + k.mass * (k.g * dy - k.g_x * dx)


@njit(cache=True, error_model="numpy", inline="always")
def potential(k, x, y):
    """A particle's potential energy at (x, y)."""
    return k.mass * (k.g * y - k.g_x * x)


@njit(cache=True, error_model="numpy")
def energy(k, pos, n):
    total = 0.0
    for i in range(n):
        total += potential(k, pos[i, 0], pos[i, 1])
    return total
