"""A model: the force modules acting on one sheet, their constants and their energy books.

:func:`build` turns the parameters into a :class:`Model`: the modules that take part (in
a fixed order: particle forces, segments, hinges, the ground, friction), the tuple of their
constants that the kernels receive, the ledger layout and the stiffness and damping of the
highest per-particle modes, from which the integrators take their time step.

    setup = Setup(sheet, numerics, spacing=a0, ground=True, gravity=True)
    model = build(setup)
    model.forces        # (gravity.Constants(...), axial.Constants(...), ...)
    model.ledger        # {"dissipated_axial_damping": acc slot, ...}
    model.mode("across", "ground")  # (K, C): bending + contact on the ground

Adding a force is adding its module to :data:`MODULES` (the order it acts in).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np

from . import state as st
from .forces import (air, axial, axial_arms, bending, bending_arms, contact, friction, gravity,
                     pair_list, self_contact)
from .forces.air import Air
from .forces.contact import Ground
from .forces.ledger import ledger_slots

#: Every force module, in the order the integrators apply them (particle forces add up in
#: this order: gravity first, so that results without air are those of the paper's code;
#: a rheology's arms after the equilibrium spring they sit beside; the pair terms last).
MODULES: tuple[ModuleType, ...] = (gravity, air, axial, axial_arms, bending, bending_arms,
                                   contact, friction, self_contact)

#: The highest per-particle modes: the longitudinal and transverse zig-zags, off and on
#: the ground (a ground mode includes the terms that act anywhere).
MODES = (("along", "anywhere"), ("across", "anywhere"), ("across", "ground"))


@dataclass(frozen=True)
class Setup:
    """What the modules derive their constants from."""

    sheet: Any  #: params.Sheet
    numerics: Any  #: params.Numerics
    spacing: float  #: a0 [m]
    ground: bool = True
    gravity: bool = True
    gravity_angle: float = 0.0  #: gravity tilted towards +x by this angle [rad]
    air: Air = field(default_factory=Air)
    surface: Ground = field(default_factory=Ground)  #: the [ground] section (if ground)
    speed_scale: float = 0.0  #: the run's speed scale [m/s] (velocity-dependent modes)


@dataclass(frozen=True)
class Model:
    modules: tuple[ModuleType, ...]
    forces: tuple  #: the modules' Constants, in order: the kernels' argument
    mass: float  #: particle mass [kg]
    modes: dict[tuple[str, str], tuple[float, float]]  #: (direction, where) -> (K, C)

    @property
    def ledger(self) -> dict[str, int]:
        """The modules' ledger entries and their ``state.acc`` slots."""
        out = {}
        for module, slot in zip(self.modules, ledger_slots(list(self.modules))):
            for j, name in enumerate(module.LEDGER):
                out[name] = slot + j
        return out

    @property
    def cacheable(self) -> bool:
        """Whether every module is part of the package (see ``integrators.step.kernel_for``)."""
        return all(m.__name__.startswith("sheetfold.") for m in self.modules)

    @property
    def ledger_names(self) -> tuple[str, ...]:
        return tuple(self.ledger)

    @property
    def has_pairs(self) -> bool:
        """Whether a module acts on pairs of the sheet's segments (self-contact)."""
        return any(m.ACTS_ON == "pair" for m in self.modules)

    @property
    def pair_entries(self) -> int:
        """The pair modules' ledger entries (``compose.pair_split_forces`` splits each)."""
        return sum(len(m.LEDGER) for m in self.modules if m.ACTS_ON == "pair")

    def pair_list(self, capacity: int, skin: float | None = None):
        """The empty neighbour list a kernel call starts with (``forces.pair_list``; its
        skin over the longest segment, None: ``pair_list.SKIN``), or None for a model
        without a pair module that keeps one (its kernels hold no code for it)."""
        if any(getattr(m, "LISTED", False) for m in self.modules):
            return pair_list.allocate(capacity, skin)
        return None

    @property
    def history_rows(self) -> int:
        """Internal variables per segment kept by the modules (rheologies): their
        ``HISTORY_ROWS``, rows of ``state.history`` in model order."""
        return sum(getattr(m, "HISTORY_ROWS", 0) for m in self.modules)

    def history_row(self, module: ModuleType) -> int:
        """The first row of ``state.history`` that this module of the model keeps."""
        row = 0
        for m in self.modules:
            if m is module:
                return row
            row += getattr(m, "HISTORY_ROWS", 0)
        raise ValueError(f"{module.__name__} is not part of this model")

    def constants(self, module: ModuleType):
        """The constants of one of the model's modules (None if it takes no part)."""
        for m, k in zip(self.modules, self.forces):
            if m is module:
                return k
        return None

    def mode(self, direction: str, where: str) -> tuple[float, float]:
        return self.modes[(direction, where)]

    def dt_limit(self) -> float:
        """The largest stable dt of semi-implicit Euler on the stiffest mode."""
        return min(stability_limit(self.mass, *kc) for kc in self.modes.values())

    def stored(self, s: st.State) -> dict[str, float]:
        """Every stored energy term at this state (kinetic and each module's)."""
        n = s.n
        out = {"kinetic": kinetic_energy(s.vel, n, self.mass)}
        for m, k in zip(self.modules, self.forces):
            if m.STORED is not None:
                out[m.STORED] = m.energy(k, s.pos, n)
            elif hasattr(m, "stored_terms"):  # energy that depends on the history too
                out.update(m.stored_terms(k, s.pos, n, s.history, self.history_row(m)))
        return out


def build(setup: Setup, extra: tuple[ModuleType, ...] = ()) -> Model:
    """The model of these parameters: the :data:`MODULES` that take part, then ``extra``
    modules (a force defined outside the package, e.g. in a test or a study)."""
    modules, forces = [], []
    for module in (*MODULES, *extra):
        k = module.constants(setup)
        if k is not None:
            modules.append(module)
            forces.append(k)
    sheet = setup.sheet
    mass = sheet.density * sheet.area * setup.spacing
    sums: dict[tuple[str, str], list[float]] = {m: [0.0, 0.0] for m in MODES}
    for module, k in zip(modules, forces):
        for direction, where, stiffness, damping in module.modes(k, setup):
            for mode in MODES:  # a term acting anywhere is in the ground mode too
                if mode[0] == direction and where in ("anywhere", mode[1]):
                    sums[mode][0] += stiffness
                    sums[mode][1] += damping
    if not setup.ground:
        del sums[("across", "ground")]
    return Model(tuple(modules), tuple(forces), mass, {m: (K, C) for m, (K, C) in sums.items()})


def stability_limit(mass: float, stiffness: float, damping: float) -> float:
    """Largest dt for which semi-implicit Euler is stable on the highest chain mode.

    For x'' + (C/m) x' + (K/m) x = 0 the update is stable iff K dt^2 + 2 C dt <= 4 m
    (Jury criterion on the 2x2 step matrix; docs/model.md).  K and C are the stiffness and
    damping of the highest mode seen by one particle.
    """
    if stiffness <= 0 and damping <= 0:
        return math.inf
    if stiffness <= 0:
        return 2.0 * mass / damping
    return (-damping + math.sqrt(damping**2 + 4.0 * mass * stiffness)) / stiffness


def kinetic_energy(vel: np.ndarray, n: int, mass: float) -> float:
    return _kinetic(vel, n, mass)


from numba import njit  # noqa: E402  (kept next to its only use)


@njit(cache=True, error_model="numpy")
def _kinetic(vel, n, mass):
    total = 0.0
    for i in range(n):
        total += 0.5 * mass * (vel[i, 0] ** 2 + vel[i, 1] ** 2)
    return total
