"""Air: quadratic pressure drag normal to the sheet and skin friction along it, in still air.
Acts on particles; dissipative (ledger ``dissipated_air_drag``).

Per unit area of sheet moving at velocity v (normal part v_n, tangential part v_t):

* pressure drag ``-0.5 rho_air C_D |v_n| v_n`` (``drag_coefficient`` C_D; ~1.2 for a flat
  plate broadside, the default);
* skin friction ``-rho_air C_f |v_t| v_t`` on its two faces together (``skin_friction`` C_f,
  the coefficient of one face: 0.5 rho_air C_f v^2 each).

Each particle carries the sheet length a0 (as its mass does), so its share of area is
``w a0`` and a uniformly moving strip feels exactly the continuum load: a strip falling
broadside reaches ``V = sqrt(2 rho h g / (rho_air C_D))``, one falling edge-on
``V = sqrt(rho h g / (rho_air C_f))``.  The sheet's direction at a particle is the sum of
its segments' unit vectors (the one segment at an end).

``[air] density = 0`` (the default, the paper) leaves the module out of the model.  At the
paper's speeds the dynamic pressure 0.5 rho_air V0^2 (~0.5 Pa at 0.94 m/s) is comparable
with the sheet's weight per area rho h g (0.39 Pa): the paper's airless sheet is an
idealisation.

Explicit in every method (a force evaluated at the step's start velocity): its relaxation
time m / (rho_air C_D w a0 |v|) is ~0.03 s at 1 m/s, far above the steps used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from numba import njit

from ..keys import key

ACTS_ON = "particle"
STORED = None
LEDGER = ("dissipated_air_drag",)
DISSIPATIVE = True


@dataclass(frozen=True)
class Air:
    """The ``[air]`` section: still air around the sheet."""

    density: float = key(0.0, "kg/m^3", "air density rho_air; 0: no air (the paper), 1.2 at "
                         "sea level (docs/model.md)")
    drag_coefficient: float = key(1.2, "-", "pressure drag coefficient C_D, normal to the sheet")
    skin_friction: float = key(0.005, "-", "skin friction coefficient C_f of one face, along "
                               "the sheet")

    def __post_init__(self) -> None:
        from ..params import _non_negative

        for name in ("density", "drag_coefficient", "skin_friction"):
            object.__setattr__(self, name, _non_negative(f"air.{name}", getattr(self, name)))


class Constants(NamedTuple):
    normal: float  #: 0.5 rho_air C_D w a0 [kg/m]: normal force / (|v_n| v_n)
    tangential: float  #: rho_air C_f w a0 [kg/m]: tangential force / (|v_t| v_t)


def constants(setup) -> Constants | None:
    air = setup.air
    if air.density <= 0.0 or (air.drag_coefficient <= 0.0 and air.skin_friction <= 0.0):
        return None
    area = setup.sheet.width * setup.spacing
    return Constants(0.5 * air.density * air.drag_coefficient * area,
                     air.density * air.skin_friction * area)


def modes(k: Constants, setup) -> list[tuple[str, str, float, float]]:
    """The drag's damping d|F|/d|v| = 2 c |v| at the speed scale of the run (the feed speed)."""
    speed = setup.speed_scale
    return [("across", "anywhere", 0.0, 2.0 * k.normal * speed),
            ("along", "anywhere", 0.0, 2.0 * k.tangential * speed)]


@njit(cache=True, error_model="numpy", inline="always")
def force(k, x, y, vx, vy, tx, ty):
    """The air's force on a particle moving at (vx, vy) where the sheet runs along (tx, ty)."""
    inv = 1.0 / math.sqrt(tx * tx + ty * ty)
    ex = tx * inv
    ey = ty * inv
    v_t = vx * ex + vy * ey
    v_n = vx * -ey + vy * ex  # along the normal (-e_y, e_x)
    f_t = -k.tangential * abs(v_t) * v_t
    f_n = -k.normal * abs(v_n) * v_n
    return f_t * ex - f_n * ey, f_t * ey + f_n * ex


@njit(cache=True, error_model="numpy", inline="always")
def impulse(k, dt, x, y, vx, vy, tx, ty):
    ax, ay = force(k, x, y, vx, vy, tx, ty)
    return dt * ax, dt * ay
