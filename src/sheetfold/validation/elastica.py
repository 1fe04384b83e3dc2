"""Appendix B: the clamped-clamped extensible elastica, by shooting and by the particle model.

A film of undeformed length L0 and thickness h, clamped at both ends (x = y = theta = 0 at
s = 0; x = L0 - Delta L, y = theta = 0 at s = L0), is shortened by Delta L.  Past the Euler
strain it buckles; the symmetric first mode grows into a loop until the two sides of the
loop's neck touch (self-contact).  Eqs. B1-B5 of Pan, Phani & Green (2020):

    x' = (1 + eps) cos(theta),   y' = (1 + eps) sin(theta),   theta' = M / EI,
    M' = (1 + eps) (F_x sin(theta) - F_y cos(theta)),   eps = (F_x cos(theta) + F_y sin(theta)) / EA

with ' = d/ds, s the undeformed arc length.  Made dimensionless with L0 and EI the problem
has one parameter, ``beta = I / (A L0^2) = (h / L0)^2 / 12``: the equilibrium depends on
the slenderness L0/h alone (E, rho, w drop out).

The shooting solver (:func:`solve_branch`) uses the symmetry of the first mode: F_y = 0 and
the half s in [0, L0/2] is integrated from the clamp with the unknown clamp moment M(0) and
compressive force P = -F_x, to meet theta(L0/2) = 0 and x(L0/2) = (L0 - Delta L)/2.
Continuation in Delta L/L0 starts just above the critical shortening with the linear mode
as guess and extrapolates each solution from the previous two.  Self-contact: once theta
passes 90 degrees the half curve has a neck, the point where theta first reaches 90 degrees
(largest x of the lower arc); the loop closes when that point reaches the mid-line
x = (L0 - Delta L)/2.  The neck gap ``2 (x_mid - x_neck)`` is tracked and its zero found.

The particle model (:func:`simulate_branch`) clamps the film by holding both components of
the first two and last two particles, imposes each Delta L by moving the right end pair
(the interior starts from the previous equilibrium with its tangent angles scaled to fit,
a predictor that stretches nothing), and relaxes to equilibrium with numerical damping
(Eq. 8) under a stated criterion.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, root
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

from ..params import ParameterError

#: ODE tolerances of the shooting integration (relative, absolute in units of L0).
RTOL = 1e-10
ATOL = 1e-12
#: The paper's film: L0 = 40 h, 201 particles.
PAPER_SLENDERNESS = 40.0
PAPER_PARTICLES = 201
#: Target: max relative error of zeta/h, simulation vs shooting, over the loads compared.
TOLERANCE = 0.01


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


# --------------------------------------------------------------------------------------
# particle model
# --------------------------------------------------------------------------------------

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


# --------------------------------------------------------------------------------------
# the validation
# --------------------------------------------------------------------------------------

def default_loads(contact: float, critical: float) -> list[float]:
    """Delta L/L0 = 0.01, 0.02, 0.05, 0.1, 0.15, ... below self-contact, and one just before it."""
    loads = [0.01, 0.02, 0.05] + [round(x, 10) for x in np.arange(0.1, contact, 0.05)]
    last = round(contact - 0.004, 3)
    if last > loads[-1] + 0.01:
        loads.append(last)
    return [d for d in loads if 1.5 * critical < d < contact]


def effective_length_theory(slenderness: float, particles: int, loads: Sequence[float]) -> np.ndarray:
    """zeta/h of the continuum film clamped at the mid-points of the held end segments.

    Holding the first two particles fixes the direction of segment 0-1, whose mid-point is
    a0/2 from the end: the bent length is L0 - a0, shortened by the same Delta L.  This is
    the particle model's own O(a0/L0) clamp error (docs/validation.md).
    """
    r = 1.0 - 1.0 / (particles - 1)
    br = solve_branch(slenderness * r, [d / r for d in loads], stop_at_contact=False)
    return br.deflection * slenderness * r


def validate(sheet, length: float, particles: int = PAPER_PARTICLES,
             end_shortening: Sequence[float] | None = None,
             relaxation: Relaxation = Relaxation(), imperfection: float = 1e-3,
             tolerance: float = TOLERANCE, progress=None) -> tuple[dict, dict]:
    """Fig. 11: shooting branch and particle film; ``(json dict, {"branch", "points"})``."""
    import time as _time

    if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
        raise ParameterError("length", length, "a finite number > 0")
    slenderness = length / sheet.thickness
    if slenderness < 10:
        raise ParameterError("length", length, f">= 10 x thickness ({10 * sheet.thickness:g} m)",
                             "the elastica is a thin-film model")
    start = _time.perf_counter()
    branch = solve_branch(slenderness)
    if branch.contact is None:
        raise RuntimeError("no self-contact found on the branch")
    contact = branch.contact
    loads = (default_loads(contact.end_shortening, branch.critical_end_shortening)
             if end_shortening is None else sorted(float(d) for d in end_shortening))
    for d in loads:
        if not branch.critical_end_shortening < d < contact.end_shortening:
            raise ParameterError("end-shortening", d,
                                 f"between the critical {branch.critical_end_shortening:.5g} "
                                 f"and self-contact {contact.end_shortening:.5g}")
    theory_pts = solve_branch(slenderness, loads).points
    eff = effective_length_theory(slenderness, particles, loads)
    t_theory = _time.perf_counter() - start
    start = _time.perf_counter()
    sim = simulate_branch(sheet, length, particles, loads, relaxation, imperfection, progress)
    t_sim = _time.perf_counter() - start
    rows = []
    for th, s, e in zip(theory_pts, sim, eff):
        zt = th.deflection * slenderness
        err = s.deflection / zt - 1.0
        rows.append({
            "end_shortening": s.end_shortening,
            "deflection_theory": zt,
            "deflection_sim": s.deflection,
            "error": err,
            "deflection_theory_effective_length": float(e),
            "error_effective_length": s.deflection / e - 1.0,
            "force_theory": th.force,
            "relaxed": s.relaxed,
            "steps": s.steps,
            "energy_ratio": s.energy_ratio,
            "max_bending_angle_deg": s.max_bending_angle_deg,
            "pass": bool(s.relaxed and abs(err) < tolerance),
        })
    out = {
        "film": {"youngs_modulus": sheet.youngs_modulus, "density": sheet.density,
                 "width": sheet.width, "thickness": sheet.thickness, "length": length,
                 "viscosity_dynamic": sheet.viscosity, "slenderness": slenderness,
                 "particles": particles, "imperfection_h": imperfection},
        "relaxation": asdict(relaxation),
        "critical_end_shortening": branch.critical_end_shortening,
        "contact": {"end_shortening": contact.end_shortening,
                    "deflection": contact.deflection * slenderness,
                    "force": contact.force},
        "tolerance": tolerance,
        "max_abs_error": max(abs(r["error"]) for r in rows),
        "pass": all(r["pass"] for r in rows),
        "wall_seconds": {"shooting": t_theory, "particles": t_sim},
        "rows": rows,
    }
    return out, {"branch": branch, "points": sim, "theory": theory_pts}


def plot(result: dict, extras: dict, path) -> None:
    """Fig. 11 (zeta/h vs Delta L/L0), the shapes, and the relative error, to a PNG."""
    from matplotlib.figure import Figure

    branch: ElasticaBranch = extras["branch"]
    sim: list[SimulatedPoint] = extras["points"]
    slender = branch.slenderness
    length = result["film"]["length"]
    h = result["film"]["thickness"]
    rows = result["rows"]
    c = result["contact"]
    fig = Figure(figsize=(15, 4.6), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3)
    d = np.concatenate([[0.0, branch.critical_end_shortening], branch.end_shortening,
                        [c["end_shortening"]]])
    z = np.concatenate([[0.0, 0.0], branch.deflection_h, [c["deflection"]]])
    ax1.plot(d, z, "k-", lw=1.5, label="extensible elastica, shooting")
    ax1.plot([r["end_shortening"] for r in rows], [r["deflection_sim"] for r in rows], "o--",
             mfc="none", color="C0", label=f"particle model, N = {result['film']['particles']}")
    ax1.axvline(c["end_shortening"], color="0.5", ls=":", lw=1)
    ax1.annotate(f"self-contact\n$\\Delta L/L_0$ = {c['end_shortening']:.4f}",
                 (c["end_shortening"], 0.35 * c["deflection"]), ha="right", fontsize=8,
                 xytext=(-4, 0), textcoords="offset points")
    ax1.set_xlabel(r"$\Delta L / L_0$")
    ax1.set_ylabel(r"$\zeta / h$")
    ax1.set_title(f"Fig. 11: clamped film, $L_0$ = {slender:g} h")
    ax1.legend(loc="lower right", fontsize=8)
    picks = sorted({0, len(sim) // 4, len(sim) // 2, len(sim) - 1})
    for k, i in enumerate(picks):
        p = sim[i]
        th = extras["theory"][i]
        xy = shape(th, slender) * slender
        ax2.plot(xy[:, 0], xy[:, 1], "-", color=f"C{k}", lw=1.2,
                 label=f"$\\Delta L/L_0$ = {p.end_shortening:g}")
        ax2.plot(p.positions[::4, 0] / h, p.positions[::4, 1] / h, "o", ms=3, mfc="none",
                 color=f"C{k}")
    ax2.set_aspect("equal")
    ax2.set_ylim(-1.0, 1.45 * max(float(p.positions[:, 1].max()) for p in sim) / h)
    ax2.set_xlabel("x / h")
    ax2.set_ylabel("y / h")
    ax2.set_title("shapes: line shooting, symbols particles (every 4th)")
    ax2.legend(fontsize=8, loc="upper right")
    e = np.array([r["error"] for r in rows]) * 100
    ee = np.array([r["error_effective_length"] for r in rows]) * 100
    dl = [r["end_shortening"] for r in rows]
    ax3.plot(dl, e, "o-", mfc="none", label=r"vs shooting, clamped length $L_0$")
    ax3.plot(dl, ee, "s-", mfc="none",
             label=r"vs shooting, clamped length $L_0 - a_0$")
    tol = 100 * result["tolerance"]
    ax3.axhspan(-tol, tol, color="0.9", zorder=0, label=f"target $\\pm${tol:g} %")
    ax3.axhline(0, color="k", lw=0.6)
    ax3.set_xlabel(r"$\Delta L / L_0$")
    ax3.set_ylabel(r"relative error of $\zeta$ [%]")
    ax3.set_title("particle model vs theory")
    ax3.legend(fontsize=8)
    fig.savefig(path, dpi=130)
