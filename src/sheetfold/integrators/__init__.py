"""How the sheet moves: time integrators behind one small interface (:mod:`.base`).

:data:`METHODS` maps ``[numerics] method`` to the method's class.
"""

from __future__ import annotations

from .base import Method
from .implicit import ImplicitEuler, ImplicitMidpoint, ImplicitVerlet
from .semi_implicit import SemiImplicitEuler

METHODS: dict[str, type[Method]] = {
    "reference": SemiImplicitEuler,
    "implicit-euler": ImplicitEuler,
    "implicit-midpoint": ImplicitMidpoint,
    "implicit-verlet": ImplicitVerlet,
    # the fastest method that meets the accuracy contract (docs/methods.md, "Choosing fast")
    "fast": ImplicitMidpoint,
}

__all__ = ["METHODS", "Method", "SemiImplicitEuler"]
