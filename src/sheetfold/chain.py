"""A general particle chain: any initial shape and velocity, with held particles.

This is the API below the feeding set-up: the appendix validations (a clamped film under
end shortening, a simply supported beam released from its first mode) are built from it.

    chain = Chain.straight(n=51, length=1.0)           # along x from (0, 0)
    chain = chain.hold([0, -1])                        # pin both ends (x and y fixed)
    chain = chain.hold([1, -2], x=False)               # roller: only y fixed
    result = sheetfold.integrate(chain, sheet, numerics, duration=0.05)

A held component keeps its initial velocity: 0 for a fixed support, or a constant speed
for a prescribed motion (see :func:`sheetfold.simulate.integrate` for time-dependent paths).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from . import state as st


@dataclass(frozen=True)
class Chain:
    """Initial positions and velocities of N particles, and which components are held."""

    positions: np.ndarray  #: (N, 2) [m]
    velocities: np.ndarray = field(default=None)  # type: ignore[assignment]  #: (N, 2) [m/s]
    held: np.ndarray = field(default=None)  # type: ignore[assignment]  #: (N, 2) bool
    spacing: float | None = None  #: rest length a0 [m]; default: the mean initial spacing

    def __post_init__(self) -> None:
        pos = np.array(self.positions, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) < 2:
            raise ValueError(f"positions must have shape (N, 2) with N >= 2, got {pos.shape}")
        vel = np.zeros_like(pos) if self.velocities is None else np.array(self.velocities, float)
        held = (np.zeros(pos.shape, bool) if self.held is None
                else np.array(self.held, dtype=bool))
        if vel.shape != pos.shape or held.shape != pos.shape:
            raise ValueError("velocities and held must have the shape of positions")
        if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
            raise ValueError("positions and velocities must be finite")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "velocities", vel)
        object.__setattr__(self, "held", held)
        if self.spacing is None:
            a0 = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).mean())
            object.__setattr__(self, "spacing", a0)

    @classmethod
    def straight(cls, n: int, length: float, origin: Sequence[float] = (0.0, 0.0),
                 angle: float = 0.0) -> "Chain":
        """n particles evenly spaced on a straight unstressed sheet of the given length."""
        s = np.linspace(0.0, length, n)
        pos = np.column_stack([origin[0] + s * np.cos(angle), origin[1] + s * np.sin(angle)])
        return cls(pos, spacing=length / (n - 1))

    @property
    def n(self) -> int:
        return len(self.positions)

    def hold(self, index: int | Sequence[int], x: bool = True, y: bool = True) -> "Chain":
        """Hold the given particles' x and/or y velocity at its current value."""
        held = self.held.copy()
        idx = np.atleast_1d(index)
        if x:
            held[idx, 0] = True
        if y:
            held[idx, 1] = True
        return replace(self, held=held)

    def with_velocities(self, velocities: np.ndarray) -> "Chain":
        return replace(self, velocities=np.asarray(velocities, float))

    def flags(self) -> np.ndarray:
        return (self.held[:, 0] * st.HELD_X + self.held[:, 1] * st.HELD_Y).astype(np.uint8)
