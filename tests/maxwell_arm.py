"""A test force with history: a Maxwell arm (spring k1 in series with a dashpot eta) on
every segment, its internal variable the dashpot's extension u (one history row).

Exercises the history interface of :mod:`sheetfold.forces.compose` (``HISTORY_ROWS``,
``tension(..., history, row, j)``, ``advance_history``); the real rheologies are their own
modules (issue #12).  Tension T = k1 (l - a0 - u); du/dt = T / eta, advanced exactly over
a step at fixed length: u' = l - a0 - (l - a0 - u) exp(-dt k1 / eta).  Dissipation: the
dashpot's power T^2 / eta.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

ACTS_ON = "segment"
STORED = None  # (the arm's spring energy is not in the stored terms: the test reads u)
LEDGER = ("dissipated_maxwell_arm",)
DISSIPATIVE = True
HISTORY_ROWS = 1

#: set by the test before building the model
SETTINGS = {"k1": 1.0, "eta": 1.0}


class Constants(NamedTuple):
    a0: float
    k1: float
    eta: float


def constants(setup) -> Constants:
    return Constants(setup.spacing, SETTINGS["k1"], SETTINGS["eta"])


def modes(k, setup):
    return [("along", "anywhere", 4.0 * k.k1, 0.0)]


@njit(cache=True, inline="always")
def tension(k, length, rate, history, row, j):
    t = k.k1 * (length - k.a0 - history[row, j])
    return t, t * t / k.eta


@njit(cache=True, inline="always")
def advance_history(k, history, row, j, length, rate, dt):
    elastic = length - k.a0 - history[row, j]
    history[row, j] = length - k.a0 - elastic * math.exp(-dt * k.k1 / k.eta)


@njit(cache=True, inline="always")
def spring_tension(k, length):
    return 0.0


@njit(cache=True, inline="always")
def stiffness(k, inv_length):
    return 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def segment_energy(k, length):
    return 0.0


@njit(cache=True, inline="always")
def energy_change(k, length_old, length_new):
    return 0.0
