"""Equilibrium of the particle model without inertia: the ``quasistatic`` method.

:mod:`.energy` is the potential energy of the chain (axial springs, bending hinges,
gravity) with its gradient and banded Hessian; :mod:`.solve` finds equilibria on the
constrained space (held feed particles, stuck landed particles); :mod:`.continuation`
follows them as the feed pushes sheet in (docs/quasistatic.md).
"""
