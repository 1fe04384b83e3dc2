"""The clamped-clamped extensible elastica (Appendix B, Eqs. B1-B5): analytic limits and the
shooting solution of the symmetric first mode up to self-contact.

Dimensionless with L0 and EI; the one parameter is ``beta = I / (A L0^2) = (h / L0)^2 / 12``.
:func:`solve_branch` integrates the half s in [0, L0/2] from the clamp with the unknown clamp
moment M(0) and compressive force P = -F_x, to meet theta(L0/2) = 0 and
x(L0/2) = (L0 - Delta L)/2, by continuation in Delta L/L0; the neck gap locates
self-contact (:mod:`sheetfold.validation.elastica` describes the whole validation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, root
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

from ..params import ParameterError

#: ODE tolerances of the shooting integration (relative, absolute in units of L0).
RTOL = 1e-10
ATOL = 1e-12
#: The paper's film: L0 = 40 h.
PAPER_SLENDERNESS = 40.0


# --------------------------------------------------------------------------------------
# analytic limits
# --------------------------------------------------------------------------------------

def beta(slenderness: float) -> float:
    """I / (A L0^2) = (h/L0)^2 / 12 for a rectangular section."""
    return 1.0 / (12.0 * slenderness**2)


def critical_force(slenderness: float) -> float:
    """Dimensionless critical force P L0^2 / EI of the symmetric mode, extensible.

    Linearised about the straight compressed state (eps0 = -beta f) the equations give
    theta'' + (1 - beta f) f theta = 0; theta(0) = theta(1/2) = 0 (symmetric mode) needs
    (1 - beta f) f = 4 pi^2, the smaller root.  For beta -> 0, f -> 4 pi^2 (Euler).
    """
    b = beta(slenderness)
    return (1.0 - math.sqrt(1.0 - 16.0 * math.pi**2 * b)) / (2.0 * b)


def critical_end_shortening(slenderness: float) -> float:
    """Delta L / L0 at the onset of buckling: the Euler strain beta f_c ~ 4 pi^2 I / (A L0^2)."""
    return beta(slenderness) * critical_force(slenderness)


def small_deflection(end_shortening: np.ndarray | float, slenderness: float) -> np.ndarray:
    """zeta / L0 just past onset: the first mode y = (zeta/2)(1 - cos(2 pi s / L0)).

    Its inextensible end shortening is the integral of y'^2/2, pi^2 zeta^2 / (4 L0); the
    extensible film first takes the critical strain, so
    zeta / L0 = (2/pi) sqrt(Delta L/L0 - eps_c)  (leading order in the amplitude).
    """
    d = np.asarray(end_shortening, float) - critical_end_shortening(slenderness)
    return 2.0 / math.pi * np.sqrt(np.clip(d, 0.0, None))


def inextensible(modulus: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Exact inextensible clamped-clamped elastica, symmetric mode: (Delta L/L0, zeta/L0).

    The pendulum analogy theta'' + k^2 sin(theta) = 0 with amplitude alpha,
    p = sin(alpha/2): the clamp-to-inflection quarter has length K(p)/k, so k L0 = 4 K(p);
    the ends are x(L0) = L0 (2 E(p)/K(p) - 1) apart and the mid-point rises
    zeta = 4 p / k.  Hence Delta L/L0 = 2 (1 - E/K), zeta/L0 = p / K.
    (scipy's ellipk/ellipe take the parameter m = p^2.)
    """
    p = np.asarray(modulus, float)
    k, e = ellipk(p**2), ellipe(p**2)
    return 2.0 * (1.0 - e / k), p / k


def inextensible_contact() -> tuple[float, float]:
    """Self-contact of the inextensible clamped loop, from elliptic integrals: (Delta L/L0, zeta/L0).

    With sin(theta/2) = p sn(k s | p^2), x(s) = (2 E(phi | m) - F(phi | m)) / k,
    phi = am(k s).  The neck (first theta = 90 deg, sn = 1/(sqrt(2) p)) has
    x_neck / L0 = (2 E(phi) - F(phi)) / (4 K); the mid-line is x_mid / L0 = E/K - 1/2.
    Contact: 2 E(phi) - F(phi) = 4 E - 2 K.  Independent of the shooting code, for tests.
    """
    def gap(p):
        m = p * p
        phi = math.asin(1.0 / (math.sqrt(2.0) * p))
        k, e = ellipk(m), ellipe(m)
        return (4 * e - 2 * k) - (2 * ellipeinc(phi, m) - ellipkinc(phi, m))
    p = brentq(gap, 1.0 / math.sqrt(2.0) + 1e-9, 1.0 - 1e-12, xtol=1e-15)
    d, z = inextensible(p)
    return float(d), float(z)



# --------------------------------------------------------------------------------------
# shooting
# --------------------------------------------------------------------------------------

def _rhs(b: float, f: float):
    def rhs(s, u):
        x, y, th, m = u
        c, sn = math.cos(th), math.sin(th)
        stretch = 1.0 - b * f * c  # 1 + eps, eps = F_x cos / EA with F_x = -P
        return (stretch * c, stretch * sn, m, -stretch * f * sn)
    return rhs


def _neck(sol) -> float:
    """x at the first point where theta reaches pi/2 (nan if it never does)."""
    t_ev, y_ev = sol.t_events[0], sol.y_events[0]
    return float(y_ev[0][0]) if len(t_ev) else math.nan


def _integrate(b: float, m0: float, f: float, dense: bool = False):
    def quarter_turn(s, u):
        return u[2] - 0.5 * math.pi
    quarter_turn.direction = 1.0
    return solve_ivp(_rhs(b, f), (0.0, 0.5), (0.0, 0.0, 0.0, m0), method="DOP853",
                     rtol=RTOL, atol=ATOL, events=quarter_turn, dense_output=dense)


@dataclass
class ShootingPoint:
    """One equilibrium, dimensionless (lengths / L0, moments M L0 / EI, forces P L0^2 / EI)."""

    end_shortening: float  #: Delta L / L0
    deflection: float  #: zeta / L0, mid-point y
    force: float  #: P L0^2 / EI (compression)
    clamp_moment: float  #: M(0) L0 / EI
    neck_gap: float  #: 2 (x_mid - x_neck) / L0; nan while the curve has no neck


def shoot(end_shortening: float, slenderness: float, guess: tuple[float, float]) -> ShootingPoint:
    """Solve the boundary-value problem at one Delta L/L0 from a guess (M(0), P), scaled."""
    b = beta(slenderness)
    x_mid = 0.5 * (1.0 - end_shortening)

    def residual(z):
        sol = _integrate(b, z[0], z[1])
        return [sol.y[2, -1], sol.y[0, -1] - x_mid]

    r = root(residual, np.asarray(guess, float), method="hybr", options={"xtol": 1e-13})
    res = np.abs(residual(r.x))
    if not (r.success or res.max() < 1e-10) or res.max() > 1e-8:
        raise RuntimeError(f"shooting failed at Delta L/L0 = {end_shortening:.6g}: {r.message}"
                           f" (residual {res.max():.3g})")
    m0, f = float(r.x[0]), float(r.x[1])
    sol = _integrate(b, m0, f)
    neck = _neck(sol)
    gap = 2.0 * (x_mid - neck) if math.isfinite(neck) else math.nan
    return ShootingPoint(end_shortening, float(sol.y[1, -1]), f, m0, gap)


def shape(point: ShootingPoint, slenderness: float, n: int = 401) -> np.ndarray:
    """The whole film's centre line (n, 2) in units of L0 (mirrored half solution)."""
    sol = _integrate(beta(slenderness), point.clamp_moment, point.force, dense=True)
    s = np.linspace(0.0, 0.5, n // 2 + 1)
    x, y = sol.sol(s)[0], sol.sol(s)[1]
    x_r = (1.0 - point.end_shortening) - x[::-1][1:]
    return np.column_stack([np.concatenate([x, x_r]), np.concatenate([y, y[::-1][1:]])])


@dataclass
class ElasticaBranch:
    """The symmetric branch from onset to self-contact (dimensionless, see ShootingPoint)."""

    slenderness: float  #: L0 / h
    points: list[ShootingPoint]
    critical_end_shortening: float
    contact: ShootingPoint | None  #: the equilibrium at self-contact (neck gap 0)

    @property
    def end_shortening(self) -> np.ndarray:
        return np.array([p.end_shortening for p in self.points])

    @property
    def deflection(self) -> np.ndarray:
        """zeta / L0."""
        return np.array([p.deflection for p in self.points])

    @property
    def deflection_h(self) -> np.ndarray:
        """zeta / h."""
        return self.deflection * self.slenderness

    def at(self, end_shortening: float) -> ShootingPoint:
        """Equilibrium at any Delta L/L0 on the branch, from the nearest stored point."""
        d = self.end_shortening
        i = int(np.argmin(np.abs(d - end_shortening)))
        if i > 0 and d[i] > end_shortening:
            i -= 1
        p = self.points[i]
        return shoot(end_shortening, self.slenderness, (p.clamp_moment, p.force))


def _guess_linear(delta: float, slenderness: float) -> tuple[float, float]:
    """Clamp moment and force of the linear mode: theta = pi zeta sin(2 pi s), M(0) = 2 pi^2 zeta."""
    zeta = float(small_deflection(delta, slenderness))
    return 2.0 * math.pi**2 * zeta, critical_force(slenderness)


def solve_branch(slenderness: float = PAPER_SLENDERNESS, end_shortening: Sequence[float] | None = None,
                 *, stop_at_contact: bool = True, max_end_shortening: float = 1.5,
                 onset_offset: float = 1e-3) -> ElasticaBranch:
    """Follow the symmetric branch by continuation in Delta L/L0.

    ``end_shortening``: the loads to solve at (sorted; default a grid from onset to contact,
    finer near onset).  The first point is at ``eps_c (1 + onset_offset)``, guessed from the
    linear mode; each next one starts from the linear extrapolation of the previous two.
    With ``stop_at_contact`` the branch ends at self-contact, located to 1e-10 by root
    finding on the neck gap; loads past it are dropped.
    """
    if not slenderness > 0 or not math.isfinite(slenderness):
        raise ParameterError("slenderness", slenderness, "> 0 (L0/h)")
    if 16.0 * math.pi**2 * beta(slenderness) >= 1.0:
        raise ParameterError("slenderness", slenderness, f"> {math.sqrt(16 * math.pi**2 / 12):.3g}",
                             "too stubby: the extensible film has no buckling load")
    eps_c = critical_end_shortening(slenderness)
    start = eps_c * (1.0 + onset_offset)
    if end_shortening is None:
        q_end = math.sqrt(max_end_shortening - eps_c)
        grid = eps_c + (np.linspace(0.0, q_end, 101)[1:]) ** 2
    else:
        grid = np.asarray(sorted(end_shortening), float)
        if len(grid) and grid[0] <= eps_c:
            raise ParameterError("end_shortening", float(grid[0]), f"> {eps_c:.6g}",
                                 "the film is straight below the critical strain")
    # march on the requested loads, with extra points where they are far apart; the
    # continuation variable is q = sqrt(Delta L/L0 - eps_c), in which M(0) and P are smooth
    # (M(0) ~ q, P - P_c ~ q^2 near onset)
    q_grid = np.sqrt(grid - eps_c)
    q_path = np.concatenate([[math.sqrt(start - eps_c)], q_grid])
    fill = np.linspace(q_path[0], q_path[-1], 25)
    q_all = np.unique(np.concatenate([q_path, fill]))
    wanted = set(np.round(q_grid, 13))
    points: list[ShootingPoint] = []
    prev: list[tuple[float, np.ndarray]] = []
    contact = None
    for q in q_all:
        d = eps_c + q * q
        if len(prev) >= 2:
            (q1, z1), (q2, z2) = prev[-2], prev[-1]
            guess = z2 + (z2 - z1) * (q - q2) / (q2 - q1)
        elif prev:
            z = prev[-1][1]
            guess = np.array([z[0] * q / prev[-1][0], z[1]])
        else:
            guess = np.array(_guess_linear(d, slenderness))
        pt = shoot(float(d), slenderness, (guess[0], guess[1]))
        if stop_at_contact and math.isfinite(pt.neck_gap) and pt.neck_gap <= 0.0:
            contact = _contact(slenderness, (eps_c + prev[-1][0] ** 2, prev[-1][1]), pt)
            break
        prev.append((float(q), np.array([pt.clamp_moment, pt.force])))
        if round(float(q), 13) in wanted:
            points.append(pt)
    return ElasticaBranch(slenderness, points, eps_c, contact)


def _contact(slenderness: float, before: tuple[float, np.ndarray], after: ShootingPoint) -> ShootingPoint:
    d0, z0 = before
    cache = {d0: z0}

    def gap(d):
        near = min(cache, key=lambda k: abs(k - d))
        pt = shoot(d, slenderness, tuple(cache[near]))
        cache[d] = np.array([pt.clamp_moment, pt.force])
        return pt.neck_gap if math.isfinite(pt.neck_gap) else 1.0
    d = brentq(gap, d0, after.end_shortening, xtol=1e-12)
    near = min(cache, key=lambda k: abs(k - d))
    return shoot(d, slenderness, tuple(cache[near]))

