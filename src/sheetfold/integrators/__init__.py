"""How the sheet moves: time integrators behind one small interface.

A method is a class with ``name``, ``order``, ``auto_dt(derived) -> float``,
``max_dt(derived) -> (float, reason)`` and ``advance(state, p, nsteps) -> status``;
:data:`METHODS` maps ``[numerics] method`` to it.
"""

from __future__ import annotations

from .implicit import ImplicitEuler, ImplicitMidpoint, ImplicitVerlet
from .semi_implicit import SemiImplicitEuler

METHODS = {
    "reference": SemiImplicitEuler,
    "implicit-euler": ImplicitEuler,
    "implicit-midpoint": ImplicitMidpoint,
    "implicit-verlet": ImplicitVerlet,
    # the fastest method that meets the accuracy contract (docs/methods.md, "Choosing fast")
    "fast": ImplicitMidpoint,
}

__all__ = ["METHODS", "SemiImplicitEuler"]
