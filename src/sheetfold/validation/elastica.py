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

The shooting solution is :mod:`.elastica_theory`, the particle model :mod:`.elastica_film`;
this module compares them (:func:`validate`, :func:`plot`) and gathers their public names.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Sequence

import numpy as np

from ..params import ParameterError
from .elastica_film import (CLAMPED_MODE1, Relaxation, SimulatedPoint, clamped_film,
                            simulate_branch)
from .elastica_theory import (ATOL, PAPER_SLENDERNESS, RTOL, ElasticaBranch, ShootingPoint, beta,
                              critical_end_shortening, critical_force, inextensible,
                              inextensible_contact, shape, shoot, small_deflection, solve_branch)

__all__ = [
    "ATOL", "CLAMPED_MODE1", "PAPER_PARTICLES", "PAPER_SLENDERNESS", "RTOL", "TOLERANCE",
    "ElasticaBranch", "Relaxation", "ShootingPoint", "SimulatedPoint", "beta", "clamped_film",
    "critical_end_shortening", "critical_force", "default_loads", "effective_length_theory",
    "inextensible", "inextensible_contact", "plot", "shape", "shoot", "simulate_branch",
    "small_deflection", "solve_branch", "validate",
]

#: The paper's film: 201 particles (L0 = PAPER_SLENDERNESS h).
PAPER_PARTICLES = 201
#: Target: max relative error of zeta/h, simulation vs shooting, over the loads compared.
TOLERANCE = 0.01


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

