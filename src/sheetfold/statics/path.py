"""A fed sheet's quasistatic path from a :class:`..params.Problem`: the start, the steps,
the stored frames."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .continuation import FREE, HELD, LANDED, Path, land, advance, insert_if_due
from ..timestep import RULES, STATIC_METHOD
from .energy import Chain, energy
from .solve import equilibrium

#: steps per inserted particle (the step in fed length is a0 / this)
STEPS_PER_PARTICLE = RULES[STATIC_METHOD].steps_per_particle
#: a step is halved while it takes a particle deeper than this below the ground [a0]
PENETRATION_A0 = 1e-3
#: equilibrium tolerance: max force on a free coordinate [particle weights]
TOLERANCE = 1e-9


@dataclass
class Frames:
    """Stored configurations along the path: fed length [m] and positions (n_i, 2) [m]."""

    fed: list[float] = field(default_factory=list)
    pos: list[np.ndarray] = field(default_factory=list)
    landed: list[np.ndarray] = field(default_factory=list)

    def add(self, path: Path) -> None:
        self.fed.append(path.fed)
        self.pos.append(path.pos.copy())
        self.landed.append(path.status == LANDED)


def chain_of(problem) -> Chain:
    """The static chain of a problem (its model's spring, hinge and particle weight)."""
    from ..feeding import build_model

    model = build_model(problem)
    sheet, a0 = problem.sheet, problem.numerics.spacing
    return Chain(a0=a0, k_a=sheet.youngs_modulus * sheet.area / a0,
                 k_b=sheet.bending_stiffness, weight=model.mass * sheet.gravity)


def start(problem, chain: Chain | None = None) -> Path:
    """The start-up configuration of :func:`..feeding.initial_state` as a path (not yet
    in equilibrium: the first :func:`follow` step settles it)."""
    from ..feeding import held_count, initial_state

    state, constants, _ = initial_state(problem)
    n = int(state.counts[0])
    pos = np.array(state.pos[:n], dtype=float)
    status = np.full(n, FREE, dtype=np.int8)
    status[n - held_count(problem):] = HELD
    path = Path(chain or chain_of(problem), pos, status, float(constants.feed_y),
                problem.numerics.options.insertion == "matched")
    land(path, pos)  # the lower end, resting on the ground where the start put it
    return path


def follow(path: Path, fed_length: float, *, every: float,
           stop: Callable[[Path], bool] | None = None,
           steps_per_particle: int = STEPS_PER_PARTICLE) -> Frames:
    """Continue ``path`` until ``fed_length`` [m] (or ``stop``), storing a frame every
    ``every`` of fed length and at every landing away from the laid sheet's end (a
    possible touchdown: its configuration is then stored exactly)."""
    frames = Frames()
    a0 = path.chain.a0
    velocity = None
    _first_settle(path)
    frames.add(path)
    next_frame = every
    while path.fed < fed_length - 1e-12 * a0:
        reach = max((i for _, i, _ in path.landings), default=-1)
        landed = len(path.landings)
        _, velocity = advance(path, min(a0 / steps_per_particle, fed_length - path.fed),
                              velocity, penetration=PENETRATION_A0 * a0, tol=TOLERANCE,
                              min_step=1e-4 * a0)
        if insert_if_due(path):
            velocity = np.vstack([velocity, np.zeros(2)])
        jumped = any(i > reach + 1 for _, i, _ in path.landings[landed:])
        if path.fed >= next_frame - 1e-9 * a0 or jumped:
            frames.add(path)
            next_frame = max(next_frame, path.fed - path.fed % every + every)
        if stop is not None and stop(path):
            break
    if frames.fed[-1] != path.fed:
        frames.add(path)
    return frames


def _first_settle(path: Path) -> None:
    """The start in equilibrium, the particles on the ground kept there: the start-up's
    lower end rests on the ground where the perturbation put it (its reaction is about
    zero in the hanging start; releasing it would let it swing under the feed and lose the
    symmetry breaking), the feed's first step presses it down."""
    sol = equilibrium(path.chain, path.pos, path.free, tol=TOLERANCE)
    path.pos = sol.pos
    land(path, path.pos)
    path.residual = sol.residual
    path.initial_energy = energy(path.chain, path.pos)
