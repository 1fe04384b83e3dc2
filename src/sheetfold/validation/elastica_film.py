"""The particle model of the clamped film (Appendix B): clamped by holding both components of
the first two and last two particles, shortened load by load (the right end pair moved, the
interior predicted by scaling its tangent angles), and relaxed to equilibrium with numerical
damping (Eq. 8) under a stated criterion."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from ..params import ParameterError

#: Clamped straight beam, first mode: omega_1 = BETA1^2 sqrt(EI / (rho A)) / L^2.
CLAMPED_MODE1 = 4.730040744862704


@dataclass(frozen=True)
class Relaxation:
    """When a load step counts as relaxed, and how the motion is damped meanwhile.

    Relaxed when, at two consecutive checks ``check_interval`` first-mode periods apart,
    kinetic / elastic energy < ``energy_ratio`` and the mid-point moved less than
    ``deflection_change`` h since the previous check.  Damping: the paper's numerical
    damping of Eq. 8, ``numerical_damping`` = lambda per step (0.001), or, with
    ``critical_multiple`` set, a rate (lambda = rate dt) of that many times the critical
    rate 2 omega_1 of the straight clamped film's first mode, which makes the relaxation
    take the same number of first-mode periods whatever dt is.  Neither changes the
    equilibrium, only how fast it is reached (docs/validation.md).
    """

    energy_ratio: float = 1e-10
    deflection_change: float = 1e-6  #: in units of h
    check_interval: float = 0.25  #: first-mode periods between checks
    numerical_damping: float = 0.001  #: lambda per step (paper)
    critical_multiple: float | None = None  #: or a rate, in units of 2 omega_1
    max_periods: float = 2000.0  #: give up (and flag the step) after this many periods

    def __post_init__(self) -> None:
        for key in ("energy_ratio", "deflection_change", "check_interval", "max_periods"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise ParameterError(f"relaxation.{key}", v, "> 0")
        if not (0 < self.numerical_damping < 1):
            raise ParameterError("relaxation.numerical_damping", self.numerical_damping,
                                 "in (0, 1)")
        if self.critical_multiple is not None and not (
                isinstance(self.critical_multiple, (int, float)) and self.critical_multiple > 0
                and math.isfinite(self.critical_multiple)):
            raise ParameterError("relaxation.critical_multiple", self.critical_multiple, "> 0")


@dataclass
class SimulatedPoint:
    end_shortening: float  #: Delta L / L0
    deflection: float  #: zeta / h, mid-particle y at equilibrium
    relaxed: bool
    simulated_time: float  #: of the relaxation at this load [s]
    steps: int
    energy_ratio: float  #: kinetic / elastic at the end
    max_bending_angle_deg: float  #: largest turning angle at the end
    positions: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]  #: (N, 2) [m]


def _mid_y(pos: np.ndarray) -> float:
    return float(pos[len(pos) // 2, 1])


def _turning_angles(pos: np.ndarray) -> np.ndarray:
    t = np.diff(pos, axis=0)
    return np.arctan2(t[:-1, 0] * t[1:, 1] - t[:-1, 1] * t[1:, 0],
                      (t[:-1] * t[1:]).sum(axis=1))


def clamped_film(sheet, length: float, particles: int, imperfection: float = 1e-3):
    """The straight film with a first-mode nudge y = A (1 - cos(2 pi x / L0)) / 2, A in units of h.

    Both components of the first two and the last two particles are held (clamped ends).
    """
    from ..chain import Chain

    if isinstance(particles, bool) or not isinstance(particles, int) or particles < 5 \
            or particles % 2 == 0:
        raise ParameterError("particles", particles, "an odd integer >= 5",
                             "the deflection is read at the middle particle")
    chain = Chain.straight(particles, length)
    pos = chain.positions.copy()
    pos[:, 1] = 0.5 * imperfection * sheet.thickness * (1.0 - np.cos(2 * np.pi * pos[:, 0] / length))
    pos[[0, 1, -2, -1], 1] = 0.0
    return Chain(pos, spacing=chain.spacing).hold([0, 1, particles - 2, particles - 1])


def _predict(pos: np.ndarray, x_end: float) -> np.ndarray:
    """The next load's starting shape: the right end pair moved to ``x_end``.

    Predictor: keep every segment's length and scale all tangent angles by one factor c,
    found so that the end lands at ``x_end``.  The clamps stay clamped (the held end
    segments have angle 0), nothing is stretched, so the step starts without an axial
    shock (an affine squeeze of x would release a strain of the size of the load step
    and can throw the loop over to the other side).  Falls back to the affine map when no
    factor brackets the target.
    """
    seg = np.diff(pos, axis=0)
    ell = np.hypot(seg[:, 0], seg[:, 1])
    phi = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))

    def reach(c: float) -> float:
        return pos[0, 0] + float(np.sum(ell * np.cos(c * phi))) - x_end

    top = np.abs(phi).max()
    c_max = 0.98 * math.pi / top if top > 0 else 0.0
    if c_max > 1.0 and reach(1.0) > 0 > reach(c_max):
        c = brentq(reach, 1.0, c_max, xtol=1e-14)
        new = np.empty_like(pos)
        new[0] = pos[0]
        new[1:, 0] = pos[0, 0] + np.cumsum(ell * np.cos(c * phi))
        new[1:, 1] = pos[0, 1] + np.cumsum(ell * np.sin(c * phi))
        new[-2:, 1] = pos[-2:, 1]  # the held pair stays on y = 0 (any asymmetry is roundoff)
        new[-2:, 0] = x_end - (pos[-1, 0] - pos[-2:, 0])
        return new
    new = pos.copy()
    shift = pos[-1, 0] - x_end
    x1, xr = pos[1, 0], pos[-2, 0]
    new[-2:, 0] -= shift
    new[2:-2, 0] = x1 + (pos[2:-2, 0] - x1) * (xr - shift - x1) / (xr - x1)
    return new


def simulate_branch(sheet, length: float, particles: int, end_shortening: Sequence[float],
                    relaxation: Relaxation = Relaxation(), imperfection: float = 1e-3,
                    progress: Callable[[SimulatedPoint], None] | None = None
                    ) -> list[SimulatedPoint]:
    """Quasi-static continuation of the particle film through the given Delta L/L0 (sorted).

    Each load starts from the previous equilibrium (the end pair moved, the interior by
    :func:`_predict`) and is integrated, with gravity and ground off, until :class:`Relaxation`
    says it is at rest.  The time step is 0.5 x the stability limit of the chain itself
    (the ground contact spring, absent here, is taken out of the limit).
    """
    from ..chain import Chain
    from ..params import FREE_CHAIN_FEED, Numerics, derive
    from ..simulation import integrate

    loads = [float(d) for d in end_shortening]
    if any(not (0.0 < d < 1.0) for d in loads) or loads != sorted(loads):
        raise ParameterError("end_shortening", loads, "increasing values in (0, 1)")
    chain = clamped_film(sheet, length, particles, imperfection)
    a0 = chain.spacing
    omega1 = CLAMPED_MODE1**2 * math.sqrt(sheet.bending_stiffness / sheet.mass_per_length) / length**2
    period = 2 * math.pi / omega1
    base = dict(spacing=a0)
    dt = 0.5 * derive(sheet, FREE_CHAIN_FEED, Numerics(**base), ground=False).dt_stable
    if relaxation.critical_multiple is None:
        num = Numerics(**base, numerical_damping=relaxation.numerical_damping)
    else:
        num = Numerics(**base, numerical_damping_rate=relaxation.critical_multiple * 2.0 * omega1)
    h = sheet.thickness
    held = chain.held
    pos = chain.positions
    out: list[SimulatedPoint] = []
    for d in loads:
        pos = _predict(pos, (1.0 - d) * length)
        vel = np.zeros_like(pos)
        t, steps, calm, relaxed = 0.0, 0, 0, False
        zeta = _mid_y(pos)
        ratio = math.inf
        while t < relaxation.max_periods * period:
            res = integrate(Chain(pos, vel, held, spacing=a0), sheet, num,
                            duration=relaxation.check_interval * period, frames=1, dt=dt)
            pos, vel = res.positions, res.velocities
            t += res.time
            steps += res.summary["stats"]["steps"]
            e = res.summary["energy"]
            ratio = e["kinetic"] / max(e["axial"] + e["bending"], 1e-300)
            z = _mid_y(pos)
            calm = calm + 1 if (ratio < relaxation.energy_ratio
                                and abs(z - zeta) < relaxation.deflection_change * h) else 0
            zeta = z
            if calm >= 2:
                relaxed = True
                break
        angle = math.degrees(float(np.abs(_turning_angles(pos)).max()))
        pt = SimulatedPoint(d, zeta / h, relaxed, t, steps, ratio, angle, pos.copy())
        out.append(pt)
        if progress is not None:
            progress(pt)
    return out

