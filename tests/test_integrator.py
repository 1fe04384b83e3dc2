"""Semi-implicit Euler: free fall, energy conservation and its order, the stability limit,
numerical damping, and the energy ledger with every dissipative term switched on."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sheetfold as sf
from sheetfold import state as st
from sheetfold.chain import Chain
from sheetfold.integrators.semi_implicit import advance
from sheetfold.params import FREE_CHAIN_FEED, derive

PAPER = sf.Sheet(youngs_modulus=4e9, thickness=0.1, density=500.0, width=0.1)


def wavy_chain(n=21, length=1.0, amp=0.02, seed=0):
    chain = Chain.straight(n, length)
    x = chain.positions[:, 0]
    pos = chain.positions.copy()
    pos[:, 1] = amp * np.sin(math.pi * x / length) + amp / 3 * np.sin(3 * math.pi * x / length)
    vel = np.random.default_rng(seed).normal(scale=0.05, size=pos.shape)
    return Chain(pos, vel, spacing=chain.spacing)


def test_free_fall_is_the_discrete_semi_implicit_euler_solution():
    # Uniform gravity, no internal forces: y_k = y0 - g dt^2 k (k + 1) / 2 exactly.
    chain = Chain.straight(5, 1.0)
    dt = 5e-5
    res = sf.integrate(chain, PAPER, duration=0.05, frames=1, gravity=True, dt=dt)
    k = res.state.counts[st.C_STEPS]
    expected = -PAPER.gravity * dt**2 * k * (k + 1) / 2
    np.testing.assert_allclose(res.positions[:, 1], expected, rtol=1e-9)
    # and the continuum value to O(dt): |error| = g t dt / 2
    t = res.time
    assert abs(res.positions[0, 1] + PAPER.gravity * t**2 / 2) <= PAPER.gravity * t * dt


def energy_error(dt, duration=2e-3):
    res = sf.integrate(wavy_chain(), PAPER, duration=duration, frames=400, dt=dt)
    total = np.array(res.frames.energy["stored_total"])
    return np.abs(total - total[0]).max() / total[0], total


def test_energy_is_conserved_to_first_order_in_dt():
    # Symplectic Euler: no drift, and an energy error bounded by C dt.  Halving dt must
    # halve it: the ratio is 2 for a first-order method (4 would mean second order).
    d = derive(PAPER, FREE_CHAIN_FEED, sf.Numerics(spacing=0.05), ground=False)
    dt = 0.4 * d.dt_stable
    e1, total = energy_error(dt)
    e2, _ = energy_error(dt / 2)
    assert e1 < 0.05
    assert 1.7 < e1 / e2 < 2.3
    # bounded, not drifting: the second half of the record is no worse than the first
    half = len(total) // 2
    dev = np.abs(total - total[0])
    assert dev[half:].max() < 1.5 * dev[:half].max()


def test_stability_limit_is_where_the_scheme_blows_up():
    # The Jury bound K dt^2 + 2 C dt <= 4 m on the highest chain mode: 2% below it a
    # randomly kicked chain stays bounded, 10% above it blows up within 3000 steps.
    sheet = sf.Sheet(youngs_modulus=4e9, thickness=0.1, density=500.0, width=0.1,
                     viscosity=2e5)
    chain = Chain.straight(41, 1.0)
    num = sf.Numerics(spacing=chain.spacing)
    d = derive(sheet, FREE_CHAIN_FEED, num, ground=False)
    growth = {}
    for factor in (0.98, 1.1):
        dt = factor * d.dt_stable
        rng = np.random.default_rng(2)
        pos = chain.positions + rng.normal(scale=1e-7, size=chain.positions.shape)
        kicked = Chain(pos, spacing=chain.spacing)
        s, c, model, _ = sf.simulation.prepare_chain(kicked, sheet, num)
        c.dt = dt  # past the limit dt = "auto" is refused at: the kernel runs as it is asked
        advance(s, c, model.forces, 3000)
        growth[factor] = np.abs(s.pos[: s.n] - chain.positions).max() / 1e-7
    assert growth[0.98] < 10
    assert growth[1.1] > 1e6


def test_numerical_damping_per_step():
    # v_{k+1} = (1 - lambda) v_k for a free particle pair: exactly geometric.
    chain = Chain.straight(2, 1.0).with_velocities(np.array([[1.0, 0.0], [1.0, 0.0]]))
    num = sf.Numerics(spacing=1.0, numerical_damping=0.01)
    res = sf.integrate(chain, PAPER, num, duration=1e-3, frames=1, dt=1e-5)
    k = res.state.counts[st.C_STEPS]
    np.testing.assert_allclose(res.velocities[:, 0], 0.99**k, rtol=1e-10)
    # the ledger holds the kinetic energy lost
    lost = res.summary["energy"]["dissipated_numerical_damping"]
    m = PAPER.density * PAPER.area * 1.0
    assert lost == pytest.approx(2 * 0.5 * m * (1 - 0.99 ** (2 * k)), rel=1e-9)


def test_damping_rate_is_independent_of_dt():
    chain = Chain.straight(2, 1.0).with_velocities(np.array([[1.0, 0.0], [1.0, 0.0]]))
    num = sf.Numerics(spacing=1.0, numerical_damping_rate=50.0)
    v = [sf.integrate(chain, PAPER, num, duration=0.02, frames=1, dt=dt).velocities[0, 0]
         for dt in (1e-5, 5e-6)]
    # (1 - r dt)^(T/dt) -> exp(-r T) = 0.3679; O(r^2 T dt) apart
    assert v[0] == pytest.approx(math.exp(-1.0), rel=1e-3)
    assert v[1] == pytest.approx(math.exp(-1.0), rel=1e-3)


def test_energy_budget_closes_with_contact_friction_and_dampers():
    # A viscous sheet dropped flat-ish onto the frictional ground: every ledger term is
    # active.  Closure error is the O(dt) integration error of the conservative forces.
    sheet = sf.Sheet(viscosity=500.0)
    chain = wavy_chain(n=31, length=0.12, amp=0.01)
    pos = chain.positions + np.array([0.0, 0.004])
    pos[:, 1] += 0.01 * np.linspace(0, 1, len(pos))  # tilted: lands progressively
    vel = np.zeros_like(pos)
    vel[:, 0] = 0.3
    vel[:, 1] = -1.0
    res = sf.integrate(Chain(pos, vel, spacing=chain.spacing), sheet, duration=0.03,
                       frames=50, ground=True, gravity=True)
    e = res.summary["energy"]
    for term in ("dissipated_axial_damping", "dissipated_bending_damping",
                 "dissipated_contact_damping", "dissipated_friction"):
        assert e[term] > 0, term
    moved = e["stored_total"] - res.frames.energy["stored_total"][0]
    assert abs(e["residual"]) < 1e-3 * abs(moved)
