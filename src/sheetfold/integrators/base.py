"""The interface every integrator implements (as ``scipy.integrate``'s ``OdeSolver``).

A method is a class with a ``name``, an ``order`` and one ``advance(state, constants,
model, nsteps) -> status`` that moves the state by ``nsteps`` steps of size
``constants.dt`` (returning :data:`~sheetfold.state.FULL` when a fed particle would not
fit: the driver grows the state and calls again).  Its time-step rule is
:data:`sheetfold.timestep.RULES` ``[name]``: ``auto_dt`` and ``max_dt`` read it.  A method
does not name force modules: it calls the hooks of :mod:`sheetfold.forces.compose` with
``model.forces``.
"""

from __future__ import annotations

from .. import timestep


class Method:
    name = ""
    order = 1

    @classmethod
    def auto_dt(cls, derived) -> float:
        """dt = "auto" for this method."""
        return timestep.auto_dt(cls.name, derived)

    @classmethod
    def max_dt(cls, derived) -> tuple[float, str]:
        """The largest dt accepted, and what sets it (for the error message)."""
        return timestep.max_dt(cls.name, derived)

    @classmethod
    def advance(cls, state, constants, model, nsteps: int) -> int:
        raise NotImplementedError
