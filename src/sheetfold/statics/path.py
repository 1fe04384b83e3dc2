"""A fed sheet's quasistatic path from a :class:`..params.Problem`: the start, the steps,
the stored frames."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .continuation import HELD, LANDED, FREE, Path, advance, insert_if_due
from .energy import Chain

#: steps per inserted particle (the step in fed length is a0 / this)
STEPS_PER_PARTICLE = 4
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
    status[pos[:, 1] <= 0.0] = LANDED
    return Path(chain or chain_of(problem), pos, status, float(constants.feed_y),
                problem.numerics.options.insertion == "matched")


def follow(path: Path, fed_length: float, *, every: float,
           stop: Callable[[Path], bool] | None = None,
           steps_per_particle: int = STEPS_PER_PARTICLE) -> Frames:
    """Continue ``path`` until ``fed_length`` [m] (or ``stop``), storing a frame every
    ``every`` of fed length."""
    frames = Frames()
    a0 = path.chain.a0
    dL = a0 / steps_per_particle
    velocity = None
    _first_settle(path)
    frames.add(path)
    next_frame = every
    while path.fed < fed_length - 1e-12 * a0:
        step = min(dL, fed_length - path.fed)
        taken, velocity = advance(path, step, velocity, penetration=PENETRATION_A0 * a0,
                                  tol=TOLERANCE, min_step=1e-4 * a0)
        if insert_if_due(path):
            velocity = np.vstack([velocity, np.zeros(2)])
        if path.fed >= next_frame - 1e-9 * a0:
            frames.add(path)
            next_frame += every
        if stop is not None and stop(path):
            break
    if frames.fed[-1] != path.fed:
        frames.add(path)
    return frames


def _first_settle(path: Path) -> None:
    from .continuation import _settle

    _settle(path, path.pos, TOLERANCE)
