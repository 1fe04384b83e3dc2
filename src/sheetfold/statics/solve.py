"""Equilibrium on the constrained space: Newton on the free particles' degrees of freedom.

A particle is free, held (the feed) or landed (stuck: x and y fixed where it touched
down).  The held and landed ones are fixed, so the constrained problem is the energy of
:mod:`.energy` over the free particles' coordinates.  The Newton step solves the banded
Hessian by Cholesky; where the Hessian is not positive definite (near a limit point, on
the way to another branch) it is shifted until it is (a modified Newton step: a descent
direction), and every step is cut to a trust length and an energy-decreasing line search,
so the iteration only converges to equilibria with a positive semi-definite constrained
Hessian.  :func:`is_stable` is the stability check (Cholesky succeeds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .energy import BAND, Chain, energy, gradient, hessian_banded


class NoEquilibrium(RuntimeError):
    """Newton found no equilibrium within its iterations."""


@dataclass
class Solved:
    pos: np.ndarray  #: the equilibrium
    iterations: int
    shifted: int  #: Newton steps that met an indefinite Hessian
    residual: float  #: max |dE/dr| over the free coordinates / particle weight


def free_dofs(free: np.ndarray) -> np.ndarray:
    idx = np.flatnonzero(free)
    return np.column_stack([2 * idx, 2 * idx + 1]).ravel()


def _banded(c: Chain, pos: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """The constrained Hessian (rows and columns ``dofs``, ascending) in LAPACK's upper
    banded form: dropping dofs only brings the kept ones closer, so it stays in the band."""
    full = hessian_banded(c, pos)
    ab = np.zeros((BAND + 1, len(dofs)))
    for k in range(min(BAND, len(dofs) - 1) + 1):
        lo, hi = dofs[:len(dofs) - k], dofs[k:]
        gap = hi - lo
        inside = gap <= BAND
        ab[BAND - k, k:][inside] = full[BAND - gap[inside], hi[inside]]
    return ab


def _cholesky(ab: np.ndarray, shift: float) -> np.ndarray | None:
    m = ab.copy()
    m[BAND] += shift
    try:
        return sla.cholesky_banded(m, lower=False)
    except np.linalg.LinAlgError:
        return None


def is_stable(c: Chain, pos: np.ndarray, free: np.ndarray) -> bool:
    """Whether the constrained Hessian is positive definite at ``pos``."""
    dofs = free_dofs(free)
    return not len(dofs) or _cholesky(_banded(c, pos, dofs), 0.0) is not None


def lowest_eigenvalue(c: Chain, pos: np.ndarray, free: np.ndarray) -> float:
    """The smallest eigenvalue of the constrained Hessian at ``pos``, in units of
    weight / l_c (the stiffness of a bending mode of length l_c over its l_c / a0
    particles): it goes to zero at a limit point (a fold of the branch) as the square root
    of the distance in fed length, and stays of order one at a jump of the active set."""
    dofs = free_dofs(free)
    if not len(dofs):
        return float("inf")
    low = sla.eig_banded(_banded(c, pos, dofs), lower=False, eigvals_only=True,
                         select="i", select_range=(0, 0))
    return float(low[0]) * gravitobending_length(c) / c.weight


def _newton_direction(c: Chain, pos: np.ndarray, dofs: np.ndarray, g: np.ndarray
                      ) -> tuple[np.ndarray, bool]:
    """The (shifted if need be) Newton direction and whether it was shifted."""
    ab = _banded(c, pos, dofs)
    scale = float(np.abs(ab[BAND]).max())
    shift, factor = 0.0, _cholesky(ab, 0.0)
    while factor is None:
        shift = 1e-8 * scale if shift == 0.0 else 10.0 * shift
        factor = _cholesky(ab, shift)
    return -sla.cho_solve_banded((factor, False), g), shift > 0.0


def _line_search(c: Chain, pos: np.ndarray, dofs: np.ndarray, g: np.ndarray,
                 step: np.ndarray, trust: float) -> np.ndarray:
    """pos + alpha step, alpha <= 1 cut to the trust length and until the energy drops
    (Armijo; within round-off of the energy near convergence)."""
    alpha = min(1.0, trust / max(float(np.abs(step).max()), 1e-300))
    e0 = energy(c, pos)
    slope = float(g @ step)
    flat = pos.ravel()
    for _ in range(40):
        trial = flat.copy()
        trial[dofs] += alpha * step
        trial = trial.reshape(pos.shape)
        if energy(c, trial) <= e0 + 1e-4 * alpha * slope + 1e-13 * abs(e0):
            return trial
        alpha *= 0.5
    return trial


def roundoff_floor(c: Chain, pos: np.ndarray) -> float:
    """The force [particle weights] a spring makes of one rounding of the coordinates:
    ``k_a eps max|r|``, times 4; no iteration can get the residual much below it."""
    return 4.0 * np.finfo(float).eps * c.k_a * float(np.abs(pos).max()) / c.weight


def equilibrium(c: Chain, pos: np.ndarray, free: np.ndarray, *, tol: float = 1e-9,
                max_iter: int = 200, trust: float | None = None) -> Solved:
    """The equilibrium nearest ``pos`` (descent from it) with the non-free particles fixed.

    Converged when every free coordinate's force is below ``tol`` particle weights, or
    below the round-off floor :func:`roundoff_floor` where that is higher.
    """
    dofs = free_dofs(free)
    pos = np.array(pos, dtype=float)
    trust = 0.25 * c.a0 if trust is None else trust
    shifted = 0
    tol = max(tol, roundoff_floor(c, pos))
    for it in range(max_iter + 1):
        g = gradient(c, pos).ravel()[dofs]
        res = float(np.abs(g).max()) / c.weight if len(dofs) else 0.0
        if res < tol:
            return Solved(pos, it, shifted, res)
        if it == max_iter:
            break
        step, was_shifted = _newton_direction(c, pos, dofs, g)
        shifted += was_shifted
        pos = _line_search(c, pos, dofs, g, step, trust)
    raise NoEquilibrium(f"no equilibrium after {max_iter} Newton steps "
                        f"(force {res:.3g} particle weights)")


def gravitobending_length(c: Chain) -> float:
    """l_c = (EI / (weight per length))^(1/3) of the chain."""
    return (c.k_b * c.a0 / c.weight) ** (1.0 / 3.0)


def proximal_step(c: Chain, pos: np.ndarray, free: np.ndarray, shift: float, *,
                  tol: float = 1e-9, max_iter: int = 30) -> np.ndarray | None:
    """One backward-Euler step of the overdamped flow ``shift (x - x0) = -dE/dx`` from
    ``pos`` (the free coordinates; ``shift`` a drag per particle over the step, N/m), by
    Newton; None where its Hessian ``H + shift`` is not positive definite or Newton does
    not converge (take a smaller step)."""
    dofs = free_dofs(free)
    x0 = pos.ravel()[dofs].copy()
    pos = np.array(pos, dtype=float)
    tol = max(tol, roundoff_floor(c, pos))
    for _ in range(max_iter):
        g = gradient(c, pos).ravel()[dofs] + shift * (pos.ravel()[dofs] - x0)
        if float(np.abs(g).max()) < tol * c.weight:
            return pos
        factor = _cholesky(_banded(c, pos, dofs), shift)
        if factor is None:
            return None
        step = -sla.cho_solve_banded((factor, False), g)
        if float(np.abs(step).max()) > 0.25 * c.a0:
            return None
        flat = pos.ravel()
        flat[dofs] += step
        pos = flat.reshape(pos.shape)
    return None
