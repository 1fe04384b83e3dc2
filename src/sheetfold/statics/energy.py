"""The potential energy of the particle model and its derivatives (no inertia, no damping).

``E = sum_j k_a (l_j - a0)^2 / 2 + sum_i k_b theta_i^2 / (2 a0) + sum_i m g y_i``: the
axial springs of :mod:`..forces.axial`, the gradient-form hinges of :mod:`..forces.bending`
and the gravity of :mod:`..forces.gravity`, written over all segments and hinges at once
(numpy).  Degrees of freedom are ordered ``x0, y0, x1, y1, ...``; a hinge couples three
neighbouring particles, so the Hessian is banded with half-bandwidth 5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: the quarter turn R: perp(t) = R t = (-t_y, t_x)
_QUARTER = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class Chain:
    """The constants of the static problem: rest spacing ``a0`` [m], axial spring ``k_a``
    [N/m], bending stiffness ``k_b`` = EI [N m^2], particle weight ``weight`` = m g [N]."""

    a0: float
    k_a: float
    k_b: float
    weight: float


def _segments(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.diff(pos, axis=0)
    return t, np.sqrt(np.einsum("ij,ij->i", t, t))


def turning_angles(pos: np.ndarray) -> np.ndarray:
    """Signed turning angle at each interior particle (as :func:`..forces.bending.turning_angle`)."""
    t = np.diff(pos, axis=0)
    t1, t2 = t[:-1], t[1:]
    return np.arctan2(t1[:, 0] * t2[:, 1] - t1[:, 1] * t2[:, 0], np.einsum("ij,ij->i", t1, t2))


def energy(c: Chain, pos: np.ndarray) -> float:
    """Elastic plus gravitational energy [J] (gravity's zero at y = 0)."""
    _, length = _segments(pos)
    theta = turning_angles(pos)
    return float(0.5 * c.k_a * np.sum((length - c.a0) ** 2)
                 + 0.5 * c.k_b / c.a0 * np.sum(theta ** 2) + c.weight * np.sum(pos[:, 1]))


def _direction_derivatives(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d phi / dt and d^2 phi / dt^2 of the direction phi of each row of ``t``."""
    ls = np.einsum("ij,ij->i", t, t)
    perp = t @ _QUARTER.T
    g = perp / ls[:, None]
    h = _QUARTER[None] / ls[:, None, None] - 2.0 * np.einsum("ni,nj->nij", perp, t) \
        / (ls ** 2)[:, None, None]
    return g, h


def gradient(c: Chain, pos: np.ndarray) -> np.ndarray:
    """dE/dr, shape (n, 2)."""
    t, length = _segments(pos)
    grad = np.zeros_like(pos)
    f = (c.k_a * (length - c.a0) / length)[:, None] * t  # tension along each segment
    grad[1:] += f
    grad[:-1] -= f
    if len(pos) > 2:
        theta = turning_angles(pos)
        g1, _ = _direction_derivatives(t[:-1])
        g2, _ = _direction_derivatives(t[1:])
        m = (c.k_b / c.a0 * theta)[:, None]
        grad[:-2] += m * g1
        grad[1:-1] -= m * (g1 + g2)
        grad[2:] += m * g2
    grad[:, 1] += c.weight
    return grad


def _segment_blocks(c: Chain, pos: np.ndarray) -> np.ndarray:
    """Each segment's 4x4 Hessian (particles j, j+1)."""
    t, length = _segments(pos)
    e = t / length[:, None]
    ee = np.einsum("ni,nj->nij", e, e)
    k = c.k_a * (ee + (1.0 - c.a0 / length)[:, None, None] * (np.eye(2)[None] - ee))
    out = np.empty((len(k), 4, 4))
    out[:, :2, :2] = out[:, 2:, 2:] = k
    out[:, :2, 2:] = out[:, 2:, :2] = -k
    return out


def _hinge_blocks(c: Chain, pos: np.ndarray) -> np.ndarray:
    """Each hinge's 6x6 Hessian (particles i-1, i, i+1), as
    :func:`..forces.bending.hinge_stiffness` for one hinge."""
    t = np.diff(pos, axis=0)
    theta = turning_angles(pos)
    g1, h1 = _direction_derivatives(t[:-1])
    g2, h2 = _direction_derivatives(t[1:])
    grad = np.concatenate([g1, -g1 - g2, g2], axis=1)
    hess = np.zeros((len(theta), 6, 6))
    hess[:, :2, :2], hess[:, :2, 2:4] = -h1, h1
    hess[:, 2:4, :2], hess[:, 2:4, 2:4], hess[:, 2:4, 4:] = h1, h2 - h1, -h2
    hess[:, 4:, 2:4], hess[:, 4:, 4:] = -h2, h2
    return c.k_b / c.a0 * (np.einsum("ni,nj->nij", grad, grad) + theta[:, None, None] * hess)


#: half-bandwidth of the Hessian in the x0, y0, x1, y1, ... ordering (a hinge spans 6 dofs)
BAND = 5


def _add_banded(ab: np.ndarray, blocks: np.ndarray) -> None:
    """Add square blocks, block k's rows starting at dof 2 k, to the upper banded ``ab``
    (LAPACK's form: ``ab[BAND + r - c, c] = H[r, c]`` for c >= r)."""
    size = blocks.shape[1]
    r, col = np.triu_indices(size)
    start = 2 * np.arange(len(blocks))[:, None]
    flat = (BAND + r - col)[None] * ab.shape[1] + start + col[None]
    ab += np.bincount(flat.ravel(), blocks[:, r, col].ravel(), ab.size).reshape(ab.shape)


def hessian_banded(c: Chain, pos: np.ndarray) -> np.ndarray:
    """d^2E/dr^2 in upper banded form, shape (BAND + 1, 2n) (gravity is linear and adds
    nothing)."""
    ab = np.zeros((BAND + 1, 2 * len(pos)))
    _add_banded(ab, _segment_blocks(c, pos))
    if len(pos) > 2:
        _add_banded(ab, _hinge_blocks(c, pos))
    return ab


def hessian(c: Chain, pos: np.ndarray) -> sp.csr_matrix:
    """d^2E/dr^2 as a sparse symmetric matrix (2n x 2n), from :func:`hessian_banded`."""
    ab = hessian_banded(c, pos)
    upper = sp.dia_matrix((ab[::-1], np.arange(BAND + 1)), shape=(ab.shape[1],) * 2)
    return (upper + sp.triu(upper, 1).T).tocsr()
