"""A test pair term: a linear spring between two given particles (i, j), whatever lies
between them along the sheet.  Exercises the pair interface of
:mod:`sheetfold.forces.compose` (``ACTS_ON = "pair"``, ``forces(k, pos, vel, lo, n, fx,
fy)``); self-contact is its own module (issue #11).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

ACTS_ON = "pair"
STORED = "pair_spring"
LEDGER = ("dissipated_pair_damping",)
DISSIPATIVE = True

#: set by the test before building the model
SETTINGS = {"i": 0, "j": 2, "k": 1.0, "c": 0.0, "rest": 1.0}


class Constants(NamedTuple):
    i: int
    j: int
    k: float
    c: float
    rest: float


def constants(setup) -> Constants:
    s = SETTINGS
    return Constants(s["i"], s["j"], s["k"], s["c"], s["rest"])


def modes(k, setup):
    return [("along", "anywhere", 2.0 * k.k, 2.0 * k.c)]


@njit(cache=True)
def forces(k, pos, vel, lo, n, fx, fy):
    return split_forces(k, pos, vel, lo, n, fx, fy, np.zeros((n, 2)))


@njit(cache=True)
def split_forces(k, pos, vel, lo, n, fx, fy, parts):
    """The forces, the dashpot's part also into ``parts`` (x, y: its ledger entry's)."""
    dx = pos[k.j, 0] - pos[k.i, 0]
    dy = pos[k.j, 1] - pos[k.i, 1]
    length = math.sqrt(dx * dx + dy * dy)
    ex, ey = dx / length, dy / length
    rate = (vel[k.j, 0] - vel[k.i, 0]) * ex + (vel[k.j, 1] - vel[k.i, 1]) * ey
    t = k.k * (length - k.rest) + k.c * rate
    fx[k.i] += t * ex
    fy[k.i] += t * ey
    fx[k.j] -= t * ex
    fy[k.j] -= t * ey
    for i, sign in ((k.i, 1.0), (k.j, -1.0)):
        parts[i, 0] += sign * k.c * rate * ex
        parts[i, 1] += sign * k.c * rate * ey
    return k.c * rate * rate


@njit(cache=True)
def energy(k, pos, n):
    dx = pos[k.j, 0] - pos[k.i, 0]
    dy = pos[k.j, 1] - pos[k.i, 1]
    stretch = math.sqrt(dx * dx + dy * dy) - k.rest
    return 0.5 * k.k * stretch * stretch
