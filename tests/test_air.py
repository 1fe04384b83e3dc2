"""Air drag against closed forms, on every method: the terminal velocity of a strip falling
broadside and edge-on, the decay of a released strip's velocity, and the drag's
dissipation in the energy ledger."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sheetfold as sf
from sheetfold.chain import Chain
from sheetfold.forces.air import Air

METHODS = ["reference", "implicit-euler", "implicit-verlet", "implicit-midpoint"]
#: A soft sheet (E = 3 MPa): the strip moves as a rigid body, so its stiffness does not
#: matter, and a soft one allows a step of 2e-5 s for every method.  rho h g = 0.39 Pa, the
#: paper's sheet.
SHEET = sf.Sheet(youngs_modulus=3e6, thickness=1e-4, density=400.0, width=1.0)
DT = 2e-5
RHO_AIR = 1.2


def _strip(angle: float, n: int = 11, length: float = 0.1, speed=(0.0, 0.0)) -> Chain:
    chain = Chain.straight(n, length, angle=angle)
    return chain.with_velocities(np.tile(speed, (n, 1)))


def _fall(method: str, angle: float, air: Air, duration: float, gravity: bool = True,
          speed=(0.0, 0.0)):
    num = sf.Numerics(method=method)
    return sf.integrate(_strip(angle, speed=speed), SHEET, num, duration=duration, frames=40,
                        gravity=gravity, air=air, dt=DT)


def _frame_velocities(res) -> tuple[np.ndarray, np.ndarray]:
    times = np.array(res.frames.time)
    vel = np.array([v.mean(axis=0) for v in res.frames.velocities])
    return times, vel


@pytest.mark.parametrize("method", METHODS)
def test_terminal_velocity_broadside(method):
    # Horizontal strip: m dv/dt = -m g + 0.5 rho_air C_D (w a0) v^2, v(t) = V tanh(g t / V)
    # with V = sqrt(2 rho h g / (rho_air C_D)) = 0.738 m/s.  The schemes' error is O(g dt)
    # = 2e-4 m/s per unit time constant: 2e-3 V bounds it with a margin of ~5; a drag
    # coefficient off by 1 % would miss by 5e-3 V.
    air = Air(density=RHO_AIR, drag_coefficient=1.2, skin_friction=0.0)
    v_t = math.sqrt(2 * SHEET.density * SHEET.thickness * SHEET.gravity / (RHO_AIR * 1.2))
    res = _fall(method, 0.0, air, duration=0.6)
    t, vel = _frame_velocities(res)
    exact = -v_t * np.tanh(SHEET.gravity * t / v_t)
    np.testing.assert_allclose(vel[:, 1], exact, atol=2e-3 * v_t)
    assert vel[-1, 1] == pytest.approx(-v_t, rel=2e-3)
    assert np.abs(vel[:, 0]).max() < 1e-9  # broadside: no sideways force


@pytest.mark.parametrize("method", METHODS)
def test_terminal_velocity_edge_on(method):
    # Vertical strip falling along itself: only skin friction on its two faces,
    # rho h g = rho_air C_f V^2, V = sqrt(rho h g / (rho_air C_f)) = 2.55 m/s for C_f = 0.05;
    # the normal drag (C_D = 1.2 here) must play no part.
    air = Air(density=RHO_AIR, drag_coefficient=1.2, skin_friction=0.05)
    v_t = math.sqrt(SHEET.density * SHEET.thickness * SHEET.gravity / (RHO_AIR * 0.05))
    res = _fall(method, math.pi / 2, air, duration=2.0)
    t, vel = _frame_velocities(res)
    exact = -v_t * np.tanh(SHEET.gravity * t / v_t)
    np.testing.assert_allclose(vel[:, 1], exact, atol=2e-3 * v_t)
    assert np.abs(vel[:, 0]).max() < 1e-6 * v_t


@pytest.mark.parametrize("method", METHODS)
def test_released_strip_slows_as_the_quadratic_law(method):
    # No gravity, a strip moving broadside at v0 = 2 m/s: m dv/dt = -c v^2 with
    # c = 0.5 rho_air C_D w a0, v(t) = v0 / (1 + c v0 t / m).  The kinetic energy lost is
    # what the ledger books as dissipated_air_drag (to the schemes' round-off and the
    # O(dt^2) of the mean-velocity work: 1e-6 relative).
    air = Air(density=RHO_AIR, drag_coefficient=1.2, skin_friction=0.0)
    v0 = 2.0
    res = _fall(method, 0.0, air, duration=0.4, gravity=False, speed=(0.0, v0))
    t, vel = _frame_velocities(res)
    per_area = 0.5 * RHO_AIR * 1.2 / (SHEET.density * SHEET.thickness)  # c / m
    exact = v0 / (1.0 + per_area * v0 * t)
    np.testing.assert_allclose(vel[:, 1], exact, rtol=2e-3)
    e = res.summary["energy"]
    lost = e["kinetic"] - 0.5 * res.state.n * res.model.mass * v0**2
    assert e["dissipated_air_drag"] == pytest.approx(-lost, rel=1e-6)
    assert abs(e["residual"]) < 1e-6 * abs(lost)


def test_no_air_is_the_paper_model():
    # density 0 (the default) leaves the module out: the model and its ledger are the paper's
    res = sf.integrate(_strip(0.0), SHEET, duration=1e-3, frames=2, gravity=True, dt=DT)
    assert "dissipated_air_drag" not in res.summary["energy"]
    assert all(m.__name__ != "sheetfold.forces.air" for m in res.model.modules)


def test_air_keys_are_validated():
    with pytest.raises(sf.ParameterError, match="air.density"):
        Air(density=-1.0)
    with pytest.raises(sf.ParameterError, match="air.skin_friction"):
        Air(density=1.2, skin_friction=float("nan"))
