"""How each integrator picks its time step: one place, used by the parameters' validation,
the runs and the studies (and free of the kernels, so that the parameters can use it).

* ``reference``: semi-implicit Euler is stable up to the limit of the stiffest mode of the
  model (:meth:`sheetfold.model.Model.dt_limit`); dt = auto is DT_SAFETY of it.
* the implicit methods: the stiff terms are implicit, so dt is bounded by the explicit
  bending kicks (a fraction of their stability limit) and by the feed (FEED_STEPS steps per
  inserted particle); the largest dt accepted is MAX_FRACTION of the bending limit.
  Self-contact's penalty is an explicit kick too, stiffer than bending (its k is chosen
  for the bending limit's fractions, forces/self_contact.py); its own stability limit
  (``Derived.dt_self_contact``) caps both the auto dt and the largest accepted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .model import stability_limit

#: dt = auto picks this fraction of the stability limit (reference method).
DT_SAFETY = 0.5


@dataclass(frozen=True)
class Explicit:
    """The reference method's rule."""

    def auto(self, derived) -> float:
        return DT_SAFETY * derived.dt_stable

    def limit(self, derived) -> tuple[float, str]:
        return derived.dt_stable, (f"stability limit of semi-implicit Euler, set by the "
                                   f"{derived.dt_limiting_term} term")

    def describe(self) -> str:
        return f"{DT_SAFETY:g} x the stability limit of the stiffest mode"


@dataclass(frozen=True)
class BendingBound:
    """The implicit methods' rule: bounded by the explicit bending kicks and the feed."""

    name: str
    max_fraction: float  #: largest dt accepted / bending limit (measured, docs/methods.md)
    bending_fraction: float = 1.0 / 16.0  #: dt = auto: this fraction of the bending limit ...
    feed_steps: int = 40  #: ... and at most a0 / (feed_steps V0)

    @staticmethod
    def bending_limit(d) -> float:
        """Stability limit of the explicit bending kicks: K dt^2 + 2 C dt <= 4 m on the
        transverse zig-zag (K = 16 k_b / a0^3, C = 16 c_b / a0^2)."""
        a0 = d.spacing_lc * d.gravitobending_length
        c_b = d.axial_damping / d.axial_stiffness * d.bending_stiffness / a0
        return stability_limit(d.particle_mass, 16.0 * d.bending_stiffness / a0**3,
                               16.0 * c_b / a0**2)

    @staticmethod
    def feed_limit(d) -> float:
        """a0 / V0: the feed inserts at most one particle per step."""
        a0 = d.spacing_lc * d.gravitobending_length
        # g from l_c^3 = k_b / (m/a0 g);  V0 = Fr sqrt(g H)
        g = d.bending_stiffness / (d.particle_mass / a0 * d.gravitobending_length**3)
        v0 = d.froude * math.sqrt(g * d.height_lc * d.gravitobending_length)
        return a0 / v0 if v0 > 0 else math.inf

    def auto(self, d) -> float:
        return min(self.bending_fraction * self.bending_limit(d),
                   self.feed_limit(d) / self.feed_steps, d.dt_self_contact)

    def limit(self, d) -> tuple[float, str]:
        bounds = [
            (self.max_fraction * self.bending_limit(d),
             f"{self.max_fraction:g} x the stability limit of {self.name}'s explicit "
             "bending kicks (transverse zig-zag mode), the margin its implicit "
             "stage needs at the ground (measured, docs/methods.md)"),
            (self.feed_limit(d), "the feed inserts at most one particle per step: V0 dt <= a0"),
            (d.dt_self_contact, "the stability limit of self-contact's explicit penalty kick "
             "(4 k dt^2 + 8 c dt <= 4 m, with friction 8 c_t dt <= 4 m: "
             "forces/self_contact.py kick_dt_limit)"),
        ]
        return min(bounds, key=lambda bound: bound[0])

    def describe(self) -> str:
        return (f"the smallest of 1/{round(1 / self.bending_fraction)} of the explicit bending "
                f"kicks' stability limit, a0 / ({self.feed_steps} V0) and, with self-contact, "
                "its kick's stability limit")


@dataclass(frozen=True)
class Static:
    """The quasistatic method's "step": none in time.  Its path advances the fed length by
    a0 / STATIC_STEPS per step (:mod:`sheetfold.statics`); dt is that step over V0, the
    time the frames are stamped with."""

    steps_per_particle: int = 4

    def auto(self, d) -> float:
        return BendingBound.feed_limit(d) / self.steps_per_particle

    def limit(self, d) -> tuple[float, str]:
        return math.inf, "the quasistatic method has no time step"

    def describe(self) -> str:
        return f"none (a path of equilibria, a0 / {self.steps_per_particle} of fed length a step)"


#: the equilibrium-continuation method's name (docs/quasistatic.md)
STATIC_METHOD = "quasistatic"

#: ``[numerics] method`` -> its rule.  "fast" names the fastest method that meets the
#: accuracy contract (docs/methods.md, "Choosing fast").
RULES = {
    "reference": Explicit(),
    # with the ground, the one-step linearisation of the stage is less forgiving than the
    # kicks (the fed dynamic case goes unstable at 0.94 of the limit, creates energy at 1/2)
    "implicit-euler": BendingBound("implicit-euler", 1.0 / 4.0),
    "implicit-verlet": BendingBound("implicit-verlet", 1.0 / 4.0),
    # where the midpoint particles meet the backward-Euler ones at the ground, a hard impact
    # goes unstable above ~1/8 of the limit (measured: bench/pyelastica_compare.py set-up)
    "implicit-midpoint": BendingBound("implicit-midpoint", 1.0 / 8.0),
}
RULES["fast"] = RULES["implicit-midpoint"]
RULES[STATIC_METHOD] = Static()

#: The method names ``[numerics] method`` accepts.
METHOD_NAMES = tuple(RULES)


def auto_dt(method: str, derived) -> float:
    return RULES[method].auto(derived)


def max_dt(method: str, derived) -> tuple[float, str]:
    return RULES[method].limit(derived)
