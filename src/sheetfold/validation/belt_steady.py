"""U = V0: the sheet's stationary shape is a static heavy elastica with its tension shifted.

With the belt as fast as the feed, the sheet can hang in a fixed curve from the feed to
the belt while its material flows along that curve at V0 (docs/ground.md, "The belt at
U = V0", derives it).  An element on a fixed curve flowing at constant speed V0 has the
acceleration V0^2 kappa n = V0^2 dt/ds, so momentum balance reads ``d(T t + N n)/ds +
rho A g (-y) = rho A V0^2 dt/ds``: a static heavy elastica whose tension is ``T - rho A
V0^2``.  Bending moment and shear are unchanged (the shift is along the tangent).

In units of l_c (lengths) and rho A g l_c (forces), with s from the touchdown point up to
the feed, the tangent (cos psi, sin psi), the curvature kappa = psi' and the force G that
the sheet above s exerts on the sheet below it (effective, tension shifted):

    x' = cos psi,  y' = sin psi,  psi' = kappa,  kappa' = sin psi G_x - cos psi G_y,
    G = (-T0, R + s)                                 (dG/ds = its weight per length, +y)

``T0 = T_laid - V0^2 / (g l_c)``: the laid sheet is flat and stuck to the belt, so it
keeps the tension it had at the touchdown point (where the tangent is (-1, 0) from s's
side), and ``R`` is the belt's point reaction there.  Boundary conditions: at the
touchdown y = 0, psi = pi (the sheet leaves the belt along it), kappa = 0 (the flat laid
sheet carries no moment); at the feed (clamped, pointing down) x = 0, y = H, psi = pi / 2.
Four equations, two unknown parameters (R and the hanging length L), six conditions;
solved with scipy's ``solve_bvp`` on s = L sigma.  The touchdown offset is x(0); compared
with a frame, the theory is read where it first comes down to the frames' touchdown level
(:func:`at_level`), which the tangential approach puts 0.3-0.5 l_c upstream of x(0).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Elastica(NamedTuple):
    """The stationary hanging sheet (lengths / l_c, forces / rho A g l_c)."""

    touchdown_offset: float  #: x of the touchdown point, downstream of the feed line
    length: float  #: sheet from the touchdown to the feed
    reaction: float  #: the belt's point reaction at the touchdown, -G_y(0)
    tension_shift: float  #: V0^2 / (g l_c)
    s: np.ndarray  #: arc length from the touchdown
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray  #: tangent angle (towards the feed) from +x


def _rhs(effective: float):
    def rhs(sigma, q, p):
        reaction, length = p
        x, y, psi, kappa = q
        g_y = reaction + length * sigma
        return length * np.vstack([np.cos(psi), np.sin(psi), kappa,
                                   -np.sin(psi) * effective - np.cos(psi) * g_y])
    return rhs


def _bc(height: float):
    def bc(qa, qb, p):
        return np.array([qa[1], qa[2] - math.pi, qa[3], qb[0], qb[1] - height,
                         qb[2] - 0.5 * math.pi])
    return bc


def _guess(height: float, radius: float, sigma: np.ndarray) -> tuple[np.ndarray, list]:
    """A quarter circle of this radius from the belt, then straight up to the feed."""
    arc = 0.5 * math.pi * radius
    length = arc + height - radius
    s = length * sigma
    on_arc = s < arc
    phi = np.minimum(s, arc) / radius
    x = np.where(on_arc, radius * np.cos(phi), 0.0) - 0.0
    y = np.where(on_arc, radius * np.sin(phi), radius + (s - arc))
    psi = np.where(on_arc, math.pi - phi, 0.5 * math.pi)
    kappa = np.where(on_arc, -1.0 / radius, 0.0)
    return np.vstack([x, y, psi, kappa]), [0.0, length]


#: the effective tension at the touchdown where the continuation starts (a gentle J)
START_EFFECTIVE = 2.0
#: largest step of the continuation in effective tension (rho A g l_c)
STEP = 0.25


def heavy_elastica(height_lc: float, laid_tension: float, tension_shift: float,
                   nodes: int = 400, tol: float = 1e-8) -> Elastica:
    """Solve the stationary shape for a laid tension (units rho A g l_c).

    ``tension_shift`` = V0^2 / (g l_c).  By continuation in the effective tension
    T0 = T_laid - shift, from ``START_EFFECTIVE`` (where a quarter circle of one l_c and a
    straight hanging part is a good first guess) in steps of at most ``STEP``, each solved
    from the previous solution.  Raises RuntimeError if a step does not converge.
    """
    target = laid_tension - tension_shift
    steps = max(1, math.ceil(abs(target - START_EFFECTIVE) / STEP))
    for shape in _family(height_lc, np.linspace(START_EFFECTIVE, target, steps + 1),
                         tension_shift, nodes, tol):
        pass
    return shape


def _family(height_lc: float, effective: np.ndarray, tension_shift: float, nodes: int = 400,
            tol: float = 1e-8):
    """The stationary shapes at the effective tensions ``effective`` (in continuation
    order, each solved from the one before), as :class:`Elastica`; raises RuntimeError at
    the first that does not converge."""
    from scipy.integrate import solve_bvp

    sigma = np.linspace(0.0, 1.0, nodes)
    q, p = _guess(height_lc, 1.0, sigma)
    fine = np.linspace(0.0, 1.0, 2001)
    for t0 in effective:
        sol = solve_bvp(_rhs(t0), _bc(height_lc), sigma, q, p, tol=tol, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"heavy elastica at T_laid - V0^2/(g l_c) = {t0:.4g}: "
                               f"{sol.message}")
        sigma, q, p = sol.x, sol.y, sol.p
        reaction, length = sol.p
        x, y, psi, _ = sol.sol(fine)
        yield Elastica(float(x[0]), float(length), -float(reaction), tension_shift,
                       length * fine, x, y, psi)


class FamilyEnd(NamedTuple):
    """The compressive end of the stationary family, where it needs the least sheet."""

    effective_tension: float  #: T_laid - V0^2/(g l_c) there (rho A g l_c)
    hanging_length: float  #: feed to the touchdown level (l_c), the family's least
    touchdown_offset: float  #: x at the touchdown level there (l_c)


def family_end(height_lc: float, level: float = 0.01, step: float = 0.05) -> FamilyEnd:
    """Follow the family down in effective tension from ``START_EFFECTIVE`` in steps of
    ``step`` until it ends (the continuation stops converging) and return its member of
    least hanging length, measured to ``level`` as the simulation's frames are.  The
    shapes depend on T_laid - V0^2/(g l_c) alone, so this holds at every V0."""
    tensions = np.arange(START_EFFECTIVE, -10.0, -step)
    best = None
    try:
        for t0, shape in zip(tensions, _family(height_lc, tensions, 0.0)):
            x, length = at_level(shape, level)
            if best is None or length < best.hanging_length:
                best = FamilyEnd(float(t0), length, x)
    except RuntimeError:  # the family's end
        pass
    return best


def _arc_from_feed(pos: np.ndarray, feed: tuple[float, float]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The particles from the top one down, and each one's arc length from the feed point
    (the top particle's distance from it plus the sheet's length down to the particle)."""
    top_down = pos[::-1]
    step = np.diff(top_down, axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(step[:, 0], step[:, 1]))])
    arc += math.hypot(top_down[0, 0] - feed[0], top_down[0, 1] - feed[1])
    return top_down, arc


def tangent_from_feed(pos: np.ndarray, feed: tuple[float, float], grid: np.ndarray
                      ) -> np.ndarray:
    """The sheet's tangent angle (from +x, towards the feed) against arc length from the
    feed point, interpolated on ``grid`` (m)."""
    top_down, arc = _arc_from_feed(pos, feed)
    step = np.diff(top_down, axis=0)
    angle = np.unwrap(np.arctan2(-step[:, 1], -step[:, 0]))
    return np.interp(grid, 0.5 * (arc[1:] + arc[:-1]), angle)


def hanging_length(pos: np.ndarray, feed: tuple[float, float], level: float) -> float:
    """Arc length of the sheet from the feed point down to where it first reaches
    ``level`` (interpolated as :func:`touchdown_x`); NaN if it does not."""
    top_down, arc = _arc_from_feed(pos, feed)
    below = np.nonzero(top_down[:, 1] <= level)[0]
    if not len(below) or below[0] == 0:
        return math.nan
    j = below[0]
    y0, y1 = top_down[j - 1, 1], top_down[j, 1]
    return float(arc[j - 1] + (arc[j] - arc[j - 1]) * (y0 - level) / (y0 - y1))


def at_level(theory: Elastica, level: float) -> tuple[float, float]:
    """The theory's (x, hanging length from the feed) where its sheet, followed down from
    the feed, first comes down to ``level`` (l_c): the touchdown as the simulation's frames
    are measured (:data:`TOUCH_LEVEL_LC`).  The sheet leaves the belt tangentially, so
    this lies well upstream of the true touchdown x(0): 0.3 to 0.5 l_c at 0.01 l_c."""
    y, n = theory.y, len(theory.y)
    k = n - 1 - int(np.nonzero(y[::-1] <= level)[0][0])  # first node at or below, from the feed
    f = (y[k + 1] - level) / (y[k + 1] - y[k])  # from node k + 1 (above) towards k
    s = theory.s[k + 1] + f * (theory.s[k] - theory.s[k + 1])
    x = theory.x[k + 1] + f * (theory.x[k] - theory.x[k + 1])
    return float(x), float(theory.length - s)


def touchdown_x(pos: np.ndarray, level: float) -> float:
    """Where the hanging sheet, followed down from the feed, first reaches ``level``
    (interpolated linearly between the particles either side)."""
    top_down = pos[::-1]
    below = np.nonzero(top_down[:, 1] <= level)[0]
    if not len(below) or below[0] == 0:
        return math.nan
    j = below[0]
    (x0, y0), (x1, y1) = top_down[j - 1], top_down[j]
    return float(x0 + (x1 - x0) * (y0 - level) / (y0 - y1))


#: the stationary-shape criterion: theta(s) from the feed changes by less than this over
#: a time l_c / V0 (the issue's)
STATIONARY_RAD = 1e-3
#: the issue's tolerances: touchdown offset (absolute) and shape, in l_c
OFFSET_TOL_LC = 0.01
SHAPE_TOL_LC = 0.02
#: the laid tension is measured on the sheet from this far downstream of the touchdown...
LAID_FROM_LC = 2.0
#: ... to this far (the sheet further on is carried off at keep_length_lc)
LAID_TO_LC = 8.0
#: the touchdown: where the hanging sheet first comes down to this height (l_c)
TOUCH_LEVEL_LC = 0.01


def problem(froude: float, height_lc: float = 3.0, spacing_lc: float = 0.125,
            fed_length_lc: float = 40.0, method: str = "fast"):
    """The paper's sheet (mu / mu_* = 2) fed from H onto a belt as fast as the feed."""
    from ..forces.contact import Ground
    from ..params import Feed, Numerics, Problem, Run, Sheet

    return Problem(sheet=Sheet(viscosity_ratio=2.0),
                   feed=Feed(froude=froude, height_lc=height_lc),
                   numerics=Numerics(method=method, spacing_lc=spacing_lc, sleeping=True),
                   ground=Ground(belt_ratio=1.0, keep_length_lc=LAID_TO_LC + 4.0),
                   run=Run(fed_length_lc=fed_length_lc, frames=int(4 * fed_length_lc)))


def measure_frame(problem, pos: np.ndarray, vel: np.ndarray) -> dict[str, float]:
    """Touchdown offset and laid tension (mean over the laid sheet LAID_FROM_LC to
    LAID_TO_LC l_c downstream of the touchdown) of one frame, in l_c and rho A g l_c."""
    from ..analysis.laid_pattern import segment_tension

    d, a0 = problem.derived, problem.numerics.spacing
    l_c = d.gravitobending_length
    x_td = touchdown_x(pos, TOUCH_LEVEL_LC * l_c)
    tension = segment_tension(pos, vel, d.axial_stiffness, d.axial_damping, a0)
    mid = 0.5 * (pos[1:, 0] + pos[:-1, 0])
    laid = (mid > x_td + LAID_FROM_LC * l_c) & (mid < x_td + LAID_TO_LC * l_c)
    weight = problem.sheet.mass_per_length * problem.sheet.gravity * l_c
    return {"touchdown_offset_lc": x_td / l_c,
            "laid_tension": float(tension[laid].mean() / weight) if laid.any() else math.nan}


def steady_row(froude: float, height_lc: float = 3.0, fed_length_lc: float = 40.0,
               spacing_lc: float = 0.125) -> dict:
    """The U = V0 row of ``sheetfold validate belt``: is the shape stationary, and how do
    the touchdown offset and the shape compare with the heavy elastica at the laid tension
    measured?  Measured over the run's last l_c / V0 (the laid tension, the offset and the
    hanging length averaged over those frames; the shape is the last frame's).  Offsets
    and hanging lengths, simulated and theoretical alike, are taken where the sheet first
    comes down to ``TOUCH_LEVEL_LC`` (:func:`at_level`); the row also has the family's
    compressive end (:func:`family_end`), the stationary shape needing the least sheet."""
    from ..simulation import simulate

    p = problem(froude, height_lc, spacing_lc, fed_length_lc)
    frames = simulate(p).frames
    l_c, v0, h = p.derived.gravitobending_length, p.feed.speed, p.feed.height
    lag = max(1, round(l_c / v0 / (frames.time[1] - frames.time[0])))
    grid = np.linspace(0.0, h, 400)  # the hanging sheet, from the feed
    last = [tangent_from_feed(frames.positions[k], (0.0, h), grid)
            for k in (-1 - lag, -1)]
    change = float(np.abs(last[1] - last[0]).max())
    seen = [measure_frame(p, frames.positions[k], frames.velocities[k])
            for k in range(-1 - lag, 0)]
    hanging = [hanging_length(frames.positions[k], (0.0, h), TOUCH_LEVEL_LC * l_c) / l_c
               for k in range(-1 - lag, 0)]
    end = family_end(height_lc, TOUCH_LEVEL_LC)
    tension = float(np.mean([m["laid_tension"] for m in seen]))
    offset = float(np.mean([m["touchdown_offset_lc"] for m in seen]))
    shift = v0 * v0 / (p.sheet.gravity * l_c)
    row = {"belt_ratio": 1.0, "froude": froude, "height_lc": height_lc,
           "laid_ratio_theory": 1.0, "laid_ratio_sim": _laid_ratio(frames, p),
           "stationary": change < STATIONARY_RAD, "theta_change_rad": change,
           "laid_tension": tension, "laid_tension_std": float(
               np.std([m["laid_tension"] for m in seen])),
           "tension_shift": shift, "touchdown_offset_sim_lc": offset,
           "touchdown_offset_sim_std_lc": float(
               np.std([m["touchdown_offset_lc"] for m in seen])),
           "hanging_length_sim_lc": float(np.mean(hanging)),
           "hanging_length_sim_std_lc": float(np.std(hanging)),
           "family_end_effective_tension": end.effective_tension,
           "family_end_hanging_length_lc": end.hanging_length,
           "family_end_touchdown_offset_lc": end.touchdown_offset}
    try:
        theory = heavy_elastica(height_lc, tension, shift)
    except RuntimeError as e:  # no stationary shape at this tension
        row.update(touchdown_offset_theory_lc=None, shape_error_lc=None, theory=str(e))
    else:
        offset_theory, hanging_theory = at_level(theory, TOUCH_LEVEL_LC)
        row.update(touchdown_offset_theory_lc=offset_theory,
                   hanging_length_theory_lc=hanging_theory,
                   shape_error_lc=shape_error(frames.positions[-1] / l_c, theory))
    row["ok"] = bool(row["stationary"] and row["shape_error_lc"] is not None
                     and abs(offset - row["touchdown_offset_theory_lc"]) <= OFFSET_TOL_LC
                     and row["shape_error_lc"] <= SHAPE_TOL_LC)
    return row


def start_on(problem, theory: Elastica, laid_tension: float, laid_lc: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (bottom particle first) of the sheet laid along the
    stationary shape ``theory`` (solved at ``laid_tension``) and flowing along it at V0:
    the held particles on the feed line, then particles along the theory's curve down to
    the touchdown, then ``laid_lc`` l_c of sheet flat on the belt at the belt's speed (for
    :func:`sheetfold.simulate`'s ``start_shape``).  Each segment is a chord of the curve
    stretched by the theory's tension there (G . t + V0^2/(g l_c), G = (-T0, s - R)), the
    laid ones by the laid tension; each hanging particle moves at V0 along the chord from
    the particle above."""
    from ..feeding import held_count

    l_c, a0 = problem.derived.gravitobending_length, problem.numerics.spacing
    v0, h = problem.feed.speed, problem.feed.height
    # the curve from the feed down, then the belt, as one polyline (m)
    curve = np.column_stack([theory.x[::-1], theory.y[::-1]]) * l_c
    belt = np.column_stack([curve[-1, 0] + np.linspace(0.0, laid_lc * l_c + 2 * a0, 400)[1:],
                            np.zeros(399)])
    line = np.vstack([curve, belt])
    effective = laid_tension - theory.tension_shift
    along = -effective * np.cos(theory.psi) + (theory.s - theory.reaction) * np.sin(theory.psi)
    weight = problem.sheet.mass_per_length * problem.sheet.gravity * l_c
    strain = (np.concatenate([along[::-1], np.full(399, effective)]) + theory.tension_shift
              ) * weight / (problem.derived.axial_stiffness * a0)
    held = held_count(problem)
    pts = [np.array([0.0, h - a0 * k]) for k in range(held)]
    j = int(np.searchsorted(line[:, 1] <= pts[-1][1], True))  # first node below the last held
    while j < len(line):
        # the next particle: where the polyline is a0 (chord) from the last one
        chord = a0 * (1.0 + strain[j])
        d = np.hypot(*(line[j:] - pts[-1]).T)
        k = int(np.argmax(d >= chord)) + j
        if d[k - j] < chord:
            break
        a, b = line[k - 1], line[k]
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if np.hypot(*(a + mid * (b - a) - pts[-1])) < chord:
                lo = mid
            else:
                hi = mid
        pts.append(a + 0.5 * (lo + hi) * (b - a))
        j = k
    top_down = np.array(pts)
    vel = np.zeros_like(top_down)
    vel[:held] = [0.0, -v0]
    step = np.diff(top_down[held - 1:], axis=0)
    vel[held:] = v0 * step / np.hypot(*step.T)[:, None]  # from the particle above: down
    on_belt = top_down[:, 1] <= 0.0
    vel[on_belt] = [problem.ground.belt_speed, 0.0]
    # the laid sheet pressed in to where the contact carries its weight, so that friction
    # holds its tension from the first step
    d = problem.derived
    top_down[on_belt, 1] = -d.particle_mass * problem.sheet.gravity / d.contact_stiffness
    return top_down[::-1].copy(), vel[::-1].copy()


def family_row(froude: float, effective_tension: float = 0.0, height_lc: float = 3.0,
               fed_length_lc: float = 10.0, spacing_lc: float = 0.125,
               method: str = "fast") -> dict:
    """Start the sheet on the stationary shape of this effective tension T0 = T_laid -
    V0^2/(g l_c) at the touchdown (:func:`start_on`, with
    ``LAID_TO_LC + 2`` l_c laid) and see whether it stays there: the theta change over
    the last l_c / V0 against ``STATIONARY_RAD``, the touchdown offset (mean over those
    frames, at the touchdown level) against the theory's, the last frame's shape against
    the theory's curve, and the laid tension measured as :func:`steady_row` does."""
    import dataclasses

    from ..simulation import simulate

    p = problem(froude, height_lc, spacing_lc, fed_length_lc, method)
    num = p.numerics
    p = p.replace(numerics=dataclasses.replace(
        num, options=dataclasses.replace(num.options, ramp_length_lc=0.0)))
    l_c, v0, h = p.derived.gravitobending_length, p.feed.speed, p.feed.height
    shift = v0 * v0 / (p.sheet.gravity * l_c)
    laid_tension = effective_tension + shift
    theory = heavy_elastica(height_lc, laid_tension, shift)
    frames = simulate(p, start_shape=start_on(p, theory, laid_tension,
                                                  LAID_TO_LC + 2.0)).frames
    lag = max(1, round(l_c / v0 / (frames.time[1] - frames.time[0])))
    grid = np.linspace(0.0, h, 400)
    first, last = (tangent_from_feed(frames.positions[k], (0.0, h), grid)
                   for k in (-1 - lag, -1))
    seen = [measure_frame(p, frames.positions[k], frames.velocities[k])
            for k in range(-1 - lag, 0)]
    offset_theory, hanging_theory = at_level(theory, TOUCH_LEVEL_LC)
    offset = float(np.mean([m["touchdown_offset_lc"] for m in seen]))
    change = float(np.abs(last - first).max())
    error = shape_error(frames.positions[-1] / l_c, theory)
    return {"belt_ratio": 1.0, "froude": froude, "height_lc": height_lc, "start": "family",
            "effective_tension_start": effective_tension,
            "laid_tension_start": laid_tension, "tension_shift": shift,
            "fed_length_lc": fed_length_lc, "spacing_lc": spacing_lc, "method": method,
            "theta_change_rad": change, "stationary": change < STATIONARY_RAD,
            "laid_tension": float(np.mean([m["laid_tension"] for m in seen])),
            "touchdown_offset_sim_lc": offset, "touchdown_offset_theory_lc": offset_theory,
            "hanging_length_sim_lc": float(np.mean(
                [hanging_length(frames.positions[k], (0.0, h), TOUCH_LEVEL_LC * l_c) / l_c
                 for k in range(-1 - lag, 0)])),
            "hanging_length_theory_lc": hanging_theory, "shape_error_lc": error,
            "ok": bool(change < STATIONARY_RAD and abs(offset - offset_theory) <= OFFSET_TOL_LC
                       and error <= SHAPE_TOL_LC)}


def shape_error(pos_lc: np.ndarray, theory: Elastica) -> float:
    """Largest distance (l_c) from a hanging particle (from the feed down to where the
    sheet first reaches the touchdown level; not the laid sheet's ripples) to the theory's
    curve."""
    top_down = pos_lc[::-1]
    low = np.nonzero(top_down[:, 1] <= TOUCH_LEVEL_LC)[0]
    hanging = top_down[: low[0] if len(low) else len(top_down)]
    curve = np.column_stack([theory.x, theory.y])
    gaps = np.hypot(*(hanging[:, None, :] - curve[None, :, :]).transpose(2, 0, 1))
    return float(gaps.min(axis=1).max())


def _laid_ratio(frames, p) -> float:
    """Rest length over belt length of the last frame's sheet lying on the belt from
    LAID_FROM_LC l_c downstream of the touchdown on (1 at U = V0)."""
    pos = frames.positions[-1]
    l_c = p.derived.gravitobending_length
    x_td = touchdown_x(pos, TOUCH_LEVEL_LC * l_c)
    laid = np.nonzero(pos[:, 0] > x_td + LAID_FROM_LC * l_c)[0]
    if len(laid) < 2:
        return math.nan
    return float((laid[-1] - laid[0]) * p.numerics.spacing / np.ptp(pos[laid, 0]))
