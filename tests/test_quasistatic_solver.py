"""The quasistatic method (sheetfold.statics): the energy's derivatives, equilibria against
closed forms and an elastica BVP, the fed path's first fold against Mahadevan & Keller,
and the inputs it refuses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp, trapezoid

from sheetfold import config
from sheetfold.checks import ParameterError
from sheetfold.forces import axial, bending
from sheetfold.statics.energy import Chain, _hinge_blocks, energy, gradient, hessian
from sheetfold.statics.solve import equilibrium, roundoff_floor
from sheetfold.studies import paper

EXAMPLE = "examples/quasistatic.toml"


def _random_chain(n=8, seed=1):
    rng = np.random.default_rng(seed)
    angles = np.cumsum(rng.normal(scale=0.6, size=n - 1))
    steps = 0.1 * (1 + 0.05 * rng.normal(size=n - 1))[:, None] * np.column_stack(
        [np.cos(angles), np.sin(angles)])
    return np.vstack([[0.0, 0.3], [0.0, 0.3] + np.cumsum(steps, axis=0)])


def test_gradient_and_hessian_are_the_energys_derivatives():
    c = Chain(a0=0.1, k_a=50.0, k_b=0.3, weight=0.02)
    pos = _random_chain()
    eps = 1e-6
    flat = pos.ravel()
    fd_g, fd_h = np.zeros(flat.size), np.zeros((flat.size, flat.size))
    for k in range(flat.size):
        up, dn = flat.copy(), flat.copy()
        up[k] += eps
        dn[k] -= eps
        up, dn = up.reshape(pos.shape), dn.reshape(pos.shape)
        fd_g[k] = (energy(c, up) - energy(c, dn)) / (2 * eps)
        fd_h[k] = (gradient(c, up) - gradient(c, dn)).ravel() / (2 * eps)
    g, h = gradient(c, pos).ravel(), hessian(c, pos).toarray()
    assert np.abs(fd_g - g).max() < 1e-6 * np.abs(g).max()
    assert np.abs(fd_h - h).max() < 1e-6 * np.abs(h).max()


def test_the_energy_is_the_dynamic_models():
    """Springs and hinges as forces/axial.py and forces/bending.py store them (the
    compiled energies), gravity m g y, hinge Hessians as bending.hinge_stiffness."""
    c = Chain(a0=0.1, k_a=50.0, k_b=0.3, weight=0.02)
    pos = _random_chain(10, seed=3)
    ka = axial.Constants(c.a0, c.k_a, 0.0)
    kb = bending.Constants(c.a0, 1.0 / c.a0, c.k_b, 0.0, 0.0)
    dynamic = axial.energy(ka, pos, len(pos)) + bending.energy(kb, pos, len(pos)) \
        + c.weight * pos[:, 1].sum()
    assert energy(c, pos) == pytest.approx(dynamic, rel=1e-7)  # bending's atan: 4e-8 rad
    blocks = _hinge_blocks(c, pos)
    for i in (0, 4, 7):
        np.testing.assert_allclose(blocks[i], bending.hinge_stiffness(kb, pos[i:i + 3]),
                                   rtol=1e-12, atol=1e-9)


def _cantilever(n_free, load):
    """A horizontal cantilever clamped by two held particles, n_free free ones, under its
    own weight: the chain, the start and the free mask.  ``load`` = q L^3 / EI."""
    length, k_b = 1.0, 1.0
    a0 = length / n_free
    q = load * k_b / length**3
    c = Chain(a0=a0, k_a=1e4 * k_b / a0**2, k_b=k_b, weight=q * a0)  # strain < 1e-4
    pos = np.column_stack([a0 * np.arange(-1, n_free + 1), np.zeros(n_free + 2)])
    free = np.ones(n_free + 2, bool)
    free[:2] = False
    return c, pos, free


def test_cantilever_small_deflection_is_the_beams():
    """The discrete chain's own linear solution (sum over hinges of theta_i times its
    lever) within 1e-4, and q L^4 / (8 EI) at first order in a0/L: whole weights lumped on
    the particles put the load's centroid a0/2 further out (+3.4 % at n = 100), and the
    Richardson extrapolation from n = 50, 100 is within 0.2 %."""
    n, load = 100, 1e-2
    c, pos, free = _cantilever(n, load)
    sol = equilibrium(c, pos, free)
    tip = -sol.pos[-1, 1]
    # discrete: hinge i (particle i = 1..n) carries M_i = m g a0 K (K + 1) / 2, K = n + 1 - i
    k = n + 1 - np.arange(1, n + 1)
    theta = c.weight * c.a0 * k * (k + 1) / 2 * c.a0 / c.k_b
    slopes = np.cumsum(theta)  # segment i -> i + 1 turned by the hinges up to i
    discrete = c.a0 * slopes.sum()
    assert tip == pytest.approx(discrete, rel=1e-4)
    beam = load / 8.0  # q L^4 / (8 EI), L = EI = 1
    assert tip == pytest.approx(beam, rel=5.0 / n)
    assert sol.residual < max(1e-9, roundoff_floor(c, sol.pos))
    half = -equilibrium(*_cantilever(n // 2, load)).pos[-1, 1]
    assert 2 * tip - half == pytest.approx(beam, rel=2e-3)


def _elastica_tip(load):
    """Tip deflection of the heavy inextensible cantilever: EI theta'' = q (L - s) cos theta,
    theta(0) = 0, theta'(L) = 0 (L = EI = 1)."""
    s = np.linspace(0.0, 1.0, 401)

    def rhs(s, u):
        return np.vstack([u[1], load * (1.0 - s) * np.cos(u[0])])

    sol = solve_bvp(rhs, lambda a, b: np.array([a[0], b[1]]), s,
                    np.zeros((2, s.size)), tol=1e-10, max_nodes=100000)
    assert sol.success
    return -trapezoid(np.sin(sol.sol(s)[0]), s)


def test_heavy_cantilever_large_deflection_is_the_elasticas():
    """q L^3 / EI = 5 (tip slope ~ 50 deg): the chain's tip deflection converges to the
    elastica's at first order in a0 (lumped weights: +5.7 %, +2.8 %, +1.4 % at n = 40, 80,
    160, measured); the Richardson extrapolation from n = 40, 80 agrees with the BVP to
    0.04 % (0.009 % from 80, 160), asserted to 0.1 %."""
    load = 5.0
    tips = {}
    for n in (40, 80):
        c, pos, free = _cantilever(n, load)
        tips[n] = -equilibrium(c, pos, free).pos[-1, 1]
    exact = _elastica_tip(load)
    assert exact > 0.45  # large deflection (small-deflection theory: 0.625)
    assert tips[80] == pytest.approx(exact, rel=0.035)
    assert 2 * tips[80] - tips[40] == pytest.approx(exact, rel=1e-3)


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    """The example's quasistatic path at a0 = 0.1 l_c through sheetfold's run code."""
    from sheetfold.analysis.folds import summarise_run
    from sheetfold.simulation import simulate

    out = tmp_path_factory.mktemp("qs")
    problem = config.load(EXAMPLE, ['numerics.method="quasistatic"'])
    result = simulate(problem, out, analyse=summarise_run)
    return result, json.loads((out / "summary.json").read_text())


def test_path_is_in_equilibrium(coarse_run):
    """Every accepted state met the tolerance (or the round-off floor); at the end the
    free particles' forces vanish and the ground only pushes."""
    from sheetfold.statics.path import chain_of

    result, summary = coarse_run
    qs = summary["quasistatic"]
    problem = config.load(EXAMPLE, ['numerics.method="quasistatic"'])
    c = chain_of(problem)
    pos = result.positions
    assert qs["max_residual_weights"] <= max(1e-9, roundoff_floor(c, pos))
    g = gradient(c, pos)
    on = pos[:, 1] == 0.0
    held = np.zeros(len(pos), bool)
    held[-2:] = True
    assert np.abs(g[~on & ~held]).max() < 1e-4 * c.weight
    assert g[on, 1].min() > -1e-6 * c.weight  # the ground's reaction dE/dy >= 0
    # every snap leaves a stable equilibrium (positive definite: the stability check)
    assert qs["snaps"] and all(j["lowest_eigenvalue_before"] > 0.0 for j in qs["snaps"])


def test_coarse_fold_is_mahadevan_kellers(coarse_run):
    """At a0 = 0.1 l_c the first fold settles at w_f = 3.2884, h_f = 0.90605 l_c (+1.73 %,
    -0.06 % against MK; docs/quasistatic.md: w_f falls to 3.2757, 3.2700, 3.2692 at a0/2,
    a0/4, a0/8, limit 3.2691, +1.13 %).
    Asserted: 2 % and 0.3 %, which the dynamic runs' far end (3.7 - 4.2 l_c from the feed
    plane, results/quasistatic.json) and their closing height (0.84 - 0.87) fail."""
    _, summary = coarse_run
    fold = summary["quasistatic"]["first_fold"]
    assert fold["closed"]
    c6 = fold["curve6"]
    assert c6["width_from_feed_lc"] == pytest.approx(paper.MK_WIDTH_LC, rel=0.02)
    assert c6["fold_height_lc"] == pytest.approx(paper.MK_HEIGHT_LC, rel=0.003)
    assert set(fold["curves"]) == {"1", "2", "3", "4", "5", "6"}
    listed = summary["folds"]["list"]
    assert listed and listed[0]["last_particle"] == fold["closing_particle"]


def test_energy_budget_of_the_path(coarse_run):
    """The feed's work (trapezoid of the held particles' forces) plus what inserted particles
    bring equals the stored energy's change plus what is dissipated, to round-off; on the
    smooth branches the path is reversible: the steps' own loss is below 1e-4 of the stored
    energy (-1.0e-6 J of 0.0296 J measured at a0 = 0.1 l_c: the trapezoid's error, shrinking
    with a0); every snap of more than 0.1 l_c dissipates (> 0), the closing one most."""
    _, summary = coarse_run
    e = summary["energy"]
    assert abs(e["residual"]) < 1e-12 * e["stored_total"] + 1e-15
    assert abs(e["dissipated_steps"]) < 1e-4 * e["stored_total"]
    big = [j for j in summary["quasistatic"]["snaps"] if j["moved_lc"] > 0.1]
    assert big and all(j["dissipated"] > 0.0 for j in big)
    assert max(big, key=lambda j: j["moved_lc"])["dissipated"] == max(j["dissipated"]
                                                                     for j in big)


@pytest.mark.slow
def test_the_steps_loss_vanishes_with_the_step():
    """Halving a0 (and so the step a0 / 4) shrinks the smooth steps' energy loss (the
    trapezoid's error, and the landings') by at least 1.5 (1.83 measured: -1.02e-6 J to
    -5.6e-7 J); the release loss at the feed stays (0.26 to 0.24 mJ: about M^2 / (2 EI)
    per fed length, docs/quasistatic.md)."""
    from sheetfold.simulation import simulate

    loss = {}
    for a in (0.1, 0.05):
        p = config.load(EXAMPLE, ['numerics.method="quasistatic"', f"numerics.spacing_lc={a}"])
        loss[a] = simulate(p).summary["energy"]
    assert abs(loss[0.1]["dissipated_steps"]) > 1.5 * abs(loss[0.05]["dissipated_steps"])
    assert loss[0.05]["dissipated_releases"] == pytest.approx(
        loss[0.1]["dissipated_releases"], rel=0.2)


def _fine_fold():
    from sheetfold.simulation import simulate

    problem = config.load(EXAMPLE, ['numerics.method="quasistatic"',
                                    "numerics.spacing_lc=0.025", "run.fed_length_lc=8.8"])
    return simulate(problem).summary["quasistatic"]["first_fold"]["curve6"]


@pytest.mark.slow
def test_fine_fold_height_is_mahadevan_kellers_within_0_3_percent():
    """a0 = 0.025 l_c (about 100 s): h_f = 0.90651 (-0.01 %); w_f = 3.2700 (+1.16 %)."""
    c6 = _fine_fold()
    assert c6["fold_height_lc"] == pytest.approx(paper.MK_HEIGHT_LC, rel=0.003)
    assert c6["width_from_feed_lc"] == pytest.approx(paper.MK_WIDTH_LC, rel=0.015)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="w_f converges to 3.2691 l_c (Richardson a0 -> 0 at "
                   "the measured order 2.8 from a0 = 0.05, 0.025, 0.0125 l_c), +1.13 % above "
                   "MK's (results/quasistatic-limit.json; docs/quasistatic.md, 'What is "
                   "missing')")
def test_fine_fold_width_is_mahadevan_kellers_within_0_3_percent():
    assert _fine_fold()["width_from_feed_lc"] == pytest.approx(paper.MK_WIDTH_LC, rel=0.003)


@pytest.mark.parametrize("key, value", [
    ("sheet.rheology", '"maxwell"'), ("sheet.self_contact", "true"),
    ("ground.belt_speed", "0.1"), ("numerics.bending_form", '"paper"'),
    ("feed.carriage_speed", "0.01")])
def test_unsupported_inputs_are_refused_by_key(key, value):
    from sheetfold.simulation import simulate

    extra = ["sheet.relaxation_time=0.01"] if value == '"maxwell"' else []
    try:
        problem = config.load(EXAMPLE, ['numerics.method="quasistatic"', f"{key}={value}",
                                        *extra])
    except ParameterError as e:  # refused by the parameters already: also by the key
        assert key in str(e)
        return
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        simulate(problem)


def test_richardson_recovers_a_known_limit_and_order():
    """v(a) = L + c a^p on halving spacings: the measured order is p and the extrapolated
    value L (to round-off); differences that do not shrink give no order (first order)."""
    from sheetfold.studies.quasistatic_limit import extrapolate

    a = [0.1, 0.05, 0.025, 0.0125]
    for p in (1.0, 1.5, 2.0):
        e = extrapolate(a, [3.0 + 0.7 * x**p for x in a])
        assert e["order"] == pytest.approx(p, rel=1e-9)
        assert e["value"] == pytest.approx(3.0, rel=1e-12)
    e = extrapolate(a, [3.0, 3.2, 3.1, 3.15])
    assert e["order"] is None and e["value"] == pytest.approx(2 * 3.15 - 3.1)


def test_extensibility_fit_recovers_a_known_exponent():
    """w(s) = w_inf + c s^-q over four slendernesses: q, w_inf and the effect at the most
    slender one recovered (bisection to 1e-9 in q)."""
    from sheetfold.studies.quasistatic_limit import extensibility

    rows = [{"closed": True, "slenderness": s, "w": 3.2 + 0.4 * s**-2.5}
            for s in (5.0, 10.0, 20.0, 400.0)]
    e = extensibility(rows, "w")
    assert e["exponent"] == pytest.approx(2.5, rel=1e-6)
    assert e["inextensible"] == pytest.approx(3.2, rel=1e-9)
    assert e["at_most_slender"] == pytest.approx(0.4 * 400.0**-2.5 / 3.2, rel=1e-4)


def test_lowest_eigenvalue_is_the_constrained_hessians():
    """solve.lowest_eigenvalue (banded) against the dense eigenvalues of the Hessian
    restricted to the free coordinates, in units of weight / l_c."""
    from sheetfold.statics.solve import free_dofs, gravitobending_length, lowest_eigenvalue

    c, pos, free = _cantilever(12, 5.0)
    pos = equilibrium(c, pos, free).pos
    free[5] = False  # a landed particle in the middle: dofs with a gap
    dofs = free_dofs(free)
    dense = np.linalg.eigvalsh(hessian(c, pos).toarray()[np.ix_(dofs, dofs)])[0]
    assert lowest_eigenvalue(c, pos, free) == pytest.approx(
        dense * gravitobending_length(c) / c.weight, rel=1e-9)
