"""Continuation in fed length: the feed pushes sheet in, the sheet stays in equilibrium.

The path parameter is the fed length L (the held particles' travel).  Each step moves the
held particles down by ``dL``, predicts the free particles by the secant of the last two
equilibria and corrects with :func:`.solve.equilibrium`.  The ground (y = 0, zero contact
thickness) is an active set: a free particle that reaches y < 0 lands, and a step that
takes one more than ``penetration`` below the ground is halved, so particles land where
they reach the ground (to within that); a landed particle is stuck (x and y fixed: no
slip) while the ground pushes on it and is released when the ground would have to pull
(its vertical reaction dE/dy < 0).  Particles are inserted at the feed as the dynamic
feed inserts them (:mod:`..feeding`: a new particle at the top once the top one has
travelled one segment, the segment as long as the first free one below, ``matched``, or
a0, ``paper``), so the discretisation is the dynamic model's.

Limit points: every accepted equilibrium is checked for stability (Cholesky of the
constrained Hessian).  Where the branch being followed ends at a fold (a limit point in
L), Newton meets an indefinite Hessian and descends to the nearest stable branch: the
step is then a jump (a snap of the quasistatic sheet), recorded in ``jumps`` with how far
the sheet moved.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .energy import Chain, gradient
from .solve import NoEquilibrium, Solved, equilibrium, is_stable

FREE, HELD, LANDED = 0, 1, 2


@dataclass
class Path:
    """The state of a continuation and what it has seen."""

    chain: Chain
    pos: np.ndarray
    status: np.ndarray  #: FREE / HELD / LANDED per particle
    feed_y: float  #: the feed point's height (x = 0)
    matched: bool  #: insertion: the new segment as long as the first free one
    fed: float = 0.0  #: fed length L [m]
    landings: list[tuple[float, int, float]] = field(default_factory=list)  #: (L, i, x)
    releases: list[tuple[float, int]] = field(default_factory=list)  #: (L, i)
    jumps: list[dict] = field(default_factory=list)
    newton: int = 0  #: Newton iterations so far
    residual: float = 0.0  #: largest equilibrium residual met [particle weights]
    max_friction_ratio: float = 0.0  #: max |R_x| / R_y over landed particles

    @property
    def free(self) -> np.ndarray:
        return self.status == FREE

    def reactions(self) -> np.ndarray:
        """The ground's force on each particle (zero on free ones): dE/dr."""
        r = gradient(self.chain, self.pos)
        r[self.status != LANDED] = 0.0
        return r


def _held_moved(path: Path, pos: np.ndarray, dL: float) -> np.ndarray:
    new = pos.copy()
    new[path.status == HELD, 1] -= dL
    return new


def _land(path: Path, pos: np.ndarray) -> bool:
    """Land the free particles at or below the ground; whether any did."""
    down = np.flatnonzero((path.status == FREE) & (pos[:, 1] <= 0.0))
    for i in down:
        pos[i, 1] = 0.0
        path.status[i] = LANDED
        path.landings.append((path.fed, int(i), float(pos[i, 0])))
    return bool(len(down))


def _release(path: Path, tol: float) -> bool:
    """Release the landed particles the ground would have to pull; whether any were."""
    r = path.reactions()
    pull = np.flatnonzero((path.status == LANDED) & (r[:, 1] < -tol * path.chain.weight))
    for i in pull:
        path.status[i] = FREE
        path.releases.append((path.fed, int(i)))
    return bool(len(pull))


def _settle(path: Path, pos: np.ndarray, tol: float) -> Solved:
    """Equilibrium with a consistent active set (landings and releases) from ``pos``."""
    for _ in range(100):
        # a jump to another branch may take many trust-length steps
        sol = equilibrium(path.chain, pos, path.free, tol=tol, max_iter=5000)
        path.newton += sol.iterations
        pos = sol.pos
        path.pos = pos
        if _land(path, pos):
            continue
        if not _release(path, 10 * tol):
            return sol
    raise NoEquilibrium("the ground's active set does not settle")


def _unstable_escape(path: Path, tol: float) -> None:
    """A saddle reached exactly: push off it along a small random direction and descend."""
    rng = np.random.default_rng(len(path.landings))
    pos = path.pos.copy()
    pos[path.free] += 1e-6 * path.chain.a0 * rng.standard_normal((int(path.free.sum()), 2))
    _settle(path, pos, tol)


def advance(path: Path, dL: float, velocity: np.ndarray | None, *, penetration: float,
            tol: float, min_step: float) -> tuple[float, np.ndarray]:
    """One accepted step of at most ``dL`` (halved until no particle goes more than
    ``penetration`` below the ground); returns the step taken and the new secant
    velocity d pos / dL."""
    while True:
        pos = _held_moved(path, path.pos, dL)
        if velocity is not None:
            pos[path.free] += dL * velocity[path.free]
        try:
            sol = equilibrium(path.chain, pos, path.free, tol=tol)
            deep = float(-sol.pos[path.free, 1].min(initial=0.0)) > penetration
        except NoEquilibrium:
            sol, deep = None, True
        if deep and dL > min_step:
            dL *= 0.5
            continue
        break
    old = path.pos
    path.newton += sol.iterations if sol is not None else 0
    path.fed += dL
    sol = _settle(path, sol.pos if sol is not None else pos, tol)
    if not is_stable(path.chain, path.pos, path.free):
        _unstable_escape(path, tol)
    moved = float(np.abs(path.pos - old).max())
    if sol.shifted or moved > 20.0 * dL:
        path.jumps.append({"fed": path.fed, "moved": moved, "shifted_steps": sol.shifted})
    path.residual = max(path.residual, sol.residual)
    r = path.reactions()
    on = (path.status == LANDED) & (r[:, 1] > 0.0)
    if on.any():
        ratio = float(np.max(np.abs(r[on, 0]) / r[on, 1]))
        path.max_friction_ratio = max(path.max_friction_ratio, ratio)
    return dL, (path.pos - old) / dL


def insert_if_due(path: Path) -> bool:
    """Add a particle at the feed once the top one has travelled one segment (as
    :func:`..feeding.insert_if_due`); release the lowest held one."""
    held = np.flatnonzero(path.status == HELD)
    top, lowest = held[-1], held[0]
    travelled = path.feed_y - path.pos[top, 1]
    if path.matched and lowest >= 1:
        new_len = float(np.hypot(*(path.pos[lowest] - path.pos[lowest - 1])))
        if travelled < new_len:
            return False
        new = [path.pos[top, 0], path.pos[top, 1] + new_len]
    else:
        if travelled < path.chain.a0:
            return False
        new = [0.0, path.feed_y]
    path.pos = np.vstack([path.pos, new])
    path.status = np.append(path.status, HELD)
    path.status[lowest] = FREE
    return True
