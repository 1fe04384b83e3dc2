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

from .energy import Chain, energy, gradient
from .solve import (NoEquilibrium, Solved, equilibrium, gravitobending_length, is_stable,
                    lowest_eigenvalue, proximal_step)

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
    max_contact_ratio: float = 0.0  #: max |sum R_x| / sum R_y over the landed sheet
    #: the last equilibrium a step ended in (positions, free mask): before an insertion
    #: frees a held particle, so its Hessian is that of a state in equilibrium
    last_equilibrium: tuple[np.ndarray, np.ndarray] | None = None
    # the energy budget [J]: the feed's work on a step is the trapezoid of the held
    # particles' forces dE/dy over their travel; on a smooth branch of equilibria it is
    # the stored energy's change to O(dL^3) (a reversible path: ``dissipated_steps`` is
    # that error), in a snap the difference is the energy the snap dissipated; inserted
    # particles bring their energy in; the step after an insertion also relaxes the
    # particle the feed let go (``dissipated_releases``: the clamp's moment M lets go of
    # it, about M^2 a0 / (2 EI) each, so M^2 / (2 EI) per fed length at any a0)
    initial_energy: float = 0.0  #: the settled start's
    feed_work: float = 0.0
    inserted: float = 0.0
    dissipated_snaps: float = 0.0
    dissipated_releases: float = 0.0
    dissipated_steps: float = 0.0
    released: bool = False  #: an insertion let a held particle go since the last step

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


def land(path: Path, pos: np.ndarray) -> bool:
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


def _deep(path: Path, pos: np.ndarray, penetration: float) -> bool:
    return float(-pos[path.free, 1].min(initial=0.0)) > penetration


def _settle(path: Path, pos: np.ndarray, tol: float, penetration: float) -> Solved | None:
    """Equilibrium with a consistent active set (landings and releases) from ``pos``; where
    Newton meets an indefinite Hessian or goes through the ground, the sheet snaps:
    :func:`relax` (returns None then)."""
    for _ in range(1000):
        try:
            sol = equilibrium(path.chain, pos, path.free, tol=tol, max_iter=60)
            path.newton += sol.iterations
            snap = bool(sol.shifted) or _deep(path, sol.pos, penetration)
        except NoEquilibrium:
            snap = True
        if snap:
            relax(path, pos, tol, penetration)
            return None
        pos = path.pos = sol.pos
        if land(path, pos):
            continue
        if not _release(path, 10 * tol):
            return sol
    raise NoEquilibrium("the ground's active set does not settle")


def _polished(path: Path, pos: np.ndarray, tol: float, penetration: float) -> bool:
    """Newton from a resting flow state: whether it converged on a stable branch with a
    consistent active set (then ``path.pos`` is the equilibrium)."""
    try:
        sol = equilibrium(path.chain, pos, path.free, tol=tol, max_iter=30)
    except NoEquilibrium:
        return False
    if sol.shifted or _deep(path, sol.pos, penetration):
        return False
    path.pos = sol.pos
    path.residual = max(path.residual, sol.residual)
    return not land(path, path.pos) and not _release(path, 10 * tol)


def relax(path: Path, pos: np.ndarray, tol: float, penetration: float) -> None:
    """A snap: the overdamped flow ``mu dx/dt = -dE/dx`` (mu the same drag on every
    particle, so a drag per length: the flow has a continuum limit) from ``pos`` by
    backward-Euler steps, the ground's active set updated after each (a step that goes
    deeper than ``penetration`` is halved: particles land where they reach the ground),
    until Newton from the state reached converges without meeting an indefinite Hessian."""
    c = path.chain
    unit = c.weight / gravitobending_length(c)  # drag [N/m] of a step of unit flow time
    tau = 1e-3
    for _ in range(100000):
        new = proximal_step(c, pos, path.free, unit / tau, tol=tol)
        if new is None or (_deep(path, new, penetration) and tau > 1e-9):
            tau *= 0.5
            continue
        moved = float(np.abs(new - pos).max())
        pos = path.pos = new
        path.newton += 1
        if land(path, pos) or _release(path, 10 * tol):
            tau = min(tau, 1e-3)
            continue
        tau = min(2.0 * tau, 1e6)
        if moved < 1e-3 * c.a0:
            if _polished(path, pos, tol, penetration):
                return
            pos = path.pos
    raise NoEquilibrium("the snap did not come to rest")


def _unstable_escape(path: Path, tol: float, penetration: float) -> None:
    """A saddle reached exactly: push off it along a small random direction and relax."""
    rng = np.random.default_rng(len(path.landings))
    pos = path.pos.copy()
    pos[path.free] += 1e-6 * path.chain.a0 * rng.standard_normal((int(path.free.sum()), 2))
    relax(path, pos, tol, penetration)


def advance(path: Path, dL: float, velocity: np.ndarray | None, *, penetration: float,
            tol: float, min_step: float) -> tuple[float, np.ndarray]:
    """One accepted step of at most ``dL`` (halved until Newton converges on the branch
    without going more than ``penetration`` below the ground, down to ``min_step``; below
    that the sheet snaps, :func:`relax`); returns the step taken and the new secant
    velocity d pos / dL."""
    e_old = energy(path.chain, path.pos)
    held = path.status == HELD
    push_old = float(gradient(path.chain, path.pos)[held, 1].sum())
    while True:
        moved = _held_moved(path, path.pos, dL)
        pos = moved.copy()
        if velocity is not None:
            pos[path.free] += dL * velocity[path.free]
        try:
            sol = equilibrium(path.chain, pos, path.free, tol=tol, max_iter=60)
            ok = not sol.shifted and not _deep(path, sol.pos, penetration)
        except NoEquilibrium:
            ok = False
        if ok or dL <= min_step:
            break
        dL *= 0.5
    old = path.pos
    before = path.last_equilibrium or (old, path.free.copy())
    path.fed += dL
    settled = None
    if ok:
        path.newton += sol.iterations
        settled = _settle(path, sol.pos, tol, penetration)
    else:
        relax(path, moved, tol, penetration)
    if not is_stable(path.chain, path.pos, path.free):
        _unstable_escape(path, tol, penetration)
        settled = None
    # the feed moves the held particles by -dL in y: work = -dL x the mean of dE/dy on them
    work = -0.5 * dL * (push_old + float(gradient(path.chain, path.pos)[held, 1].sum()))
    path.feed_work += work
    lost = e_old + work - energy(path.chain, path.pos)
    if settled is None:
        # the stability check at the limit point: the last equilibrium before the snap
        path.jumps.append({"fed": path.fed, "step": dL,
                           "moved": float(np.abs(path.pos[:len(old)] - old).max()),
                           "lowest_eigenvalue": lowest_eigenvalue(path.chain, *before),
                           "dissipated": lost})
        path.dissipated_snaps += lost
    elif path.released:
        path.residual = max(path.residual, settled.residual)
        path.dissipated_releases += lost
    else:
        path.residual = max(path.residual, settled.residual)
        path.dissipated_steps += lost
    path.released = False
    path.last_equilibrium = (path.pos.copy(), path.free.copy())
    _friction(path)
    return dL, (path.pos - old) / dL


def _friction(path: Path) -> None:
    """The largest |R_x| / R_y a stuck particle has needed (a Coulomb law's mu_s would
    have to exceed it for no slip there), and the same for the landed sheet as a whole."""
    r = path.reactions()
    on = (path.status == LANDED) & (r[:, 1] > 0.0)
    if on.any():
        ratio = float(np.max(np.abs(r[on, 0]) / r[on, 1]))
        path.max_friction_ratio = max(path.max_friction_ratio, ratio)
        whole = float(abs(r[on, 0].sum()) / r[on, 1].sum())
        path.max_contact_ratio = max(path.max_contact_ratio, whole)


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
    e_before = energy(path.chain, path.pos)
    path.pos = np.vstack([path.pos, new])
    path.status = np.append(path.status, HELD)
    path.status[lowest] = FREE
    path.inserted += energy(path.chain, path.pos) - e_before
    path.released = True
    return True
