"""The feeding boundary condition (Sec. II C) and the start-ups."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sheetfold as sf
from sheetfold import feeding
from sheetfold import state as st
from sheetfold.forces import gravity

from conftest import fast_problem


def test_paper_feeding_count_and_fed_length_equal_v0_t():
    problem = fast_problem("numerics.start=\"paper\"", "numerics.insertion=\"paper\"",
                           "run.fed_length_lc=2.03")
    res = sf.simulate(problem)
    v0, a0 = problem.feed.speed, problem.numerics.spacing
    t = res.time
    assert res.state.acc[st.A_FED] == pytest.approx(v0 * t, rel=1e-12)
    n0 = int(round(problem.feed.height / a0)) + 1
    # one particle per a0 of feeding (the top one is at most one segment below the feed)
    assert res.state.n - n0 == math.floor(v0 * t / a0 + 1e-9)


def test_ramp_start_feeds_the_requested_length():
    problem = fast_problem("run.fed_length_lc=2.0", "numerics.ramp_length_lc=1.0")
    res = sf.simulate(problem)
    fed = problem.run.fed_length
    # the kernel integrates the sin^2 ramp with the midpoint rule: O(dt) per unit time
    assert res.state.acc[st.A_FED] == pytest.approx(fed, abs=2 * problem.feed.speed * problem.dt)
    # and the time is the ramp (twice the ramp length / V0) plus the rest at V0
    l_c = problem.derived.gravitobending_length
    assert res.time == pytest.approx((fed + l_c) / problem.feed.speed, abs=problem.dt)


def test_ramp_start_is_the_hanging_equilibrium():
    # At rest, hanging from the feed and touching the ground: the net force on every free
    # particle is zero (weight carried by the tension), so nothing moves at first.
    problem = fast_problem()
    s, c, model = feeding.initial_state(problem)
    from sheetfold.integrators.semi_implicit import internal_forces

    n = s.n
    f, _, _ = internal_forces(s.pos[:n].copy(), s.vel[:n].copy(), model.forces)
    weight = model.constants(gravity).weight
    f[:, 1] -= weight
    free = slice(0, n - feeding.held_count(problem))
    # What is left is the symmetry-breaking bend's own moment, EI kappa ~ EI theta_p pi/(2H),
    # which a pinned end cannot carry: a force ~ that moment / a0 on the top free particle.
    bend = (problem.sheet.bending_stiffness * abs(problem.numerics.options.perturbation)
            * np.pi / (2 * problem.feed.height) / problem.numerics.spacing)
    assert np.abs(f[free]).max() < 2 * bend + 1e-3 * weight
    assert bend < 0.05 * weight
    assert s.pos[0, 1] == 0.0 and np.all(s.pos[1:n, 1] > 0)


def test_matched_insertion_gives_no_jump_in_strain_at_the_feed():
    # A column compressed by 1e-3 (as under an impact): the paper's insertion adds an
    # unstretched segment on top of it (a 1e-3 jump in strain, so in axial force, at the
    # released particle); matched insertion copies the strain of the segment below.
    from sheetfold.integrators.semi_implicit import advance

    jumps = {}
    for mode in ("paper", "matched"):
        problem = fast_problem("numerics.start=\"paper\"", f"numerics.insertion=\"{mode}\"",
                               "numerics.perturbation=0.0")
        s, c, model = feeding.initial_state(problem)
        n = s.n
        s.pos[:n, 1] *= 1.0 - 1e-3
        # the top particle is due for an insertion within two steps
        c.feed_y = s.pos[n - 1, 1] + c.a0 - 2 * problem.feed.speed * c.dt
        while s.n == n:
            advance(s, c, model.forces, 1)
        strain = np.linalg.norm(np.diff(s.pos[: s.n], axis=0), axis=1) / c.a0 - 1.0
        jumps[mode] = abs(strain[-1] - strain[-3])  # new segment vs the first free one
    assert jumps["paper"] == pytest.approx(1e-3, rel=0.05)
    assert jumps["matched"] < 1e-6


def test_clamped_feed_holds_the_top_two_particles_on_the_feed_line():
    for boundary, held in (("clamped", 2), ("pinned", 1)):
        res = sf.simulate(fast_problem(f"numerics.feed_boundary=\"{boundary}\""))
        n = res.state.n
        fed = (res.state.flags[:n] & st.FED) > 0
        assert fed.sum() == held and fed[n - held:].all()
        assert np.all(res.positions[n - held:, 0] == 0.0)


def test_perturbation_sign_picks_the_side_of_the_first_fold():
    sides = []
    for sign in (1, -1):
        res = sf.simulate(fast_problem(f"numerics.perturbation={sign * 0.01}",
                                       "run.fed_length_lc=2.0"))
        sides.append(np.sign(res.positions[: res.state.n // 2, 0].mean()))
    assert sides == [1.0, -1.0]


def test_landed_particles_stay_and_touchdowns_are_logged():
    res = sf.simulate(fast_problem("run.fed_length_lc=3.0"))
    landed = (res.state.flags[: res.state.n] & st.LANDED) > 0
    assert landed[0] and landed.sum() > 3
    assert res.summary["folds"]["touchdowns"] >= 0
    assert res.summary["stats"]["n_particles"] == res.state.n
