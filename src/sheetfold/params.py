"""What a sheet is: physical, feeding and numerical parameters as validated, immutable objects.

All values are SI. Each dataclass validates itself on construction and raises
:class:`ParameterError` naming the key, the value and the valid range, so a bad input
is refused before any work starts.

Nondimensional groups of Pan, Phani & Green (2020):

* ``l_c = (EI / (rho h w g))**(1/3)``  gravito-bending length
* ``H / l_c``                          feed height
* ``V0 / sqrt(g H)``                   Froude number
* ``mu / mu_*`` with ``mu_* = rho sqrt(g H^3)``  viscosity ratio
* ``a0 / l_c``                         particle spacing
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

#: Largest bending angle per particle the paper allows (Appendix B: gamma_0 - gamma_i < 30 deg).
MAX_BENDING_ANGLE = math.radians(30.0)
#: Largest curvature met in the paper's folds, in units of 1/l_c.  Measured on our runs
#: (docs/model.md, "Resolution"): the tightest loops (point contact, l_f ~ 2 l_c) reach
#: kappa l_c ~ 3; we keep a margin of 4/3.  The a-priori spacing limit is
#: MAX_BENDING_ANGLE / CURVATURE_LC, the run also monitors the real angle.
CURVATURE_LC = 4.0
#: dt = auto picks this fraction of the stability limit.
DT_SAFETY = 0.5


class ParameterError(ValueError):
    """An invalid parameter: the message names the key, its value and the valid range."""

    def __init__(self, key: str, value: Any, valid: str, hint: str = ""):
        self.key, self.value, self.valid = key, value, valid
        msg = f"invalid parameter {key} = {value!r}: must be {valid}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(key, value, "a number")
    value = float(value)
    if math.isnan(value) or math.isinf(value):
        raise ParameterError(key, value, "a finite number")
    return value


def _positive(key: str, value: Any) -> float:
    value = _number(key, value)
    if value <= 0:
        raise ParameterError(key, value, "> 0")
    return value


def _non_negative(key: str, value: Any) -> float:
    value = _number(key, value)
    if value < 0:
        raise ParameterError(key, value, ">= 0")
    return value


def _choice(key: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ParameterError(key, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


@dataclass(frozen=True)
class Sheet:
    """Material and geometry of the sheet (Kelvin-Voigt solid)."""

    youngs_modulus: float = 300e6  #: E [Pa]
    thickness: float = 100e-6  #: h [m]
    density: float = 400.0  #: rho [kg/m^3]
    viscosity: float = 0.0  #: mu [Pa s], Kelvin-Voigt dynamic viscosity
    width: float = 1.0  #: w [m]; cancels from every result, kept for forces in newtons
    gravity: float = 9.81  #: g [m/s^2]

    def __post_init__(self) -> None:
        for key in ("youngs_modulus", "thickness", "density", "width", "gravity"):
            object.__setattr__(self, key, _positive(f"sheet.{key}", getattr(self, key)))
        object.__setattr__(self, "viscosity", _non_negative("sheet.viscosity", self.viscosity))

    @property
    def area(self) -> float:
        return self.width * self.thickness

    @property
    def bending_stiffness(self) -> float:
        """EI = E w h^3 / 12 [N m^2]."""
        return self.youngs_modulus * self.width * self.thickness**3 / 12.0

    @property
    def mass_per_length(self) -> float:
        return self.density * self.area

    @property
    def gravitobending_length(self) -> float:
        """l_c = (EI / (rho h w g))^(1/3) [m]."""
        return (self.bending_stiffness / (self.mass_per_length * self.gravity)) ** (1.0 / 3.0)

    @property
    def axial_wave_speed(self) -> float:
        return math.sqrt(self.youngs_modulus / self.density)


@dataclass(frozen=True)
class Feed:
    """Where the sheet comes from: feed point at (0, height), moving down at speed."""

    height: float = 0.36  #: H [m], feed point above the ground
    speed: float = 0.94  #: V0 [m/s]

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _positive("feed.height", self.height))
        object.__setattr__(self, "speed", _positive("feed.speed", self.speed))


#: Named options for every point the paper leaves open (see docs/model.md and docs/paper-notes.md).
#: Each maps to (choices, paper-literal value, default value).
OPTION_CHOICES: dict[str, tuple[tuple[str, ...], str, str]] = {
    # Eq. 3-5 literally (lever a0(1+eps_i) resp. a0 for both arms) or the exact gradient of
    # E_b = k_b theta^2 / (2 a0) (and of the matching Rayleigh function): conservative, torque free.
    "bending_form": (("gradient", "paper"), "paper", "gradient"),
    # Static friction: exact stick (tangential velocity cancelled when |f_t| <= mu_f f_c) or the
    # paper-literal kinetic law f = -mu_f |f_c| sign(v_t), which lets resting particles creep.
    "friction_model": (("stick", "kinetic"), "kinetic", "stick"),
    # Feed point holds the sheet pinned (one particle, the paper) or clamped (vertical tangent,
    # two particles: a nip).  A physical choice: clamped folds periodically and reaches the
    # steady state of the paper's Fig. 5, robustly to every numerical option; pinned folds
    # irregularly (double touchdowns, folds of 0.8 to 9 l_c) (docs/model.md).
    "feed_boundary": (("pinned", "clamped"), "pinned", "clamped"),
    # New particle at the feed point with an unstretched segment (paper), or with the strain of
    # the segment below it so the column sees no jump in axial force (no kick).
    "insertion": (("paper", "matched"), "paper", "matched"),
    # Start: unstressed straight sheet of length H moving at V0 (paper), or the sheet hanging at
    # rest in equilibrium, touching the ground, with the feed speed ramped up smoothly.
    "start": (("paper", "ramp"), "paper", "ramp"),
}


@dataclass(frozen=True)
class Options:
    bending_form: str = OPTION_CHOICES["bending_form"][2]
    friction_model: str = OPTION_CHOICES["friction_model"][2]
    feed_boundary: str = OPTION_CHOICES["feed_boundary"][2]
    insertion: str = OPTION_CHOICES["insertion"][2]
    start: str = OPTION_CHOICES["start"][2]
    #: Normal contact damping ratio zeta_c, dashpot c_n = 2 zeta_c sqrt(k_c m) active while in
    #: contact (paper: 0, a pure penalty spring, which bounces).
    contact_damping_ratio: float = 1.0
    #: Symmetry breaking: initial tilt of the sheet [rad]; its sign picks the first fold's side.
    perturbation: float = 1e-3
    #: With start = "ramp": fed length over which the feed speed rises to V0, in units of l_c.
    ramp_length_lc: float = 1.0

    def __post_init__(self) -> None:
        for name, (choices, _, _) in OPTION_CHOICES.items():
            _choice(f"numerics.{name}", getattr(self, name), choices)
        object.__setattr__(
            self, "contact_damping_ratio",
            _non_negative("numerics.contact_damping_ratio", self.contact_damping_ratio))
        p = _number("numerics.perturbation", self.perturbation)
        if abs(p) > 0.5:
            raise ParameterError("numerics.perturbation", p, "between -0.5 and 0.5 rad")
        object.__setattr__(self, "perturbation", p)
        object.__setattr__(self, "ramp_length_lc",
                           _non_negative("numerics.ramp_length_lc", self.ramp_length_lc))

    @classmethod
    def paper(cls) -> "Options":
        """The paper-literal setting of every open point."""
        return cls(**{k: v[1] for k, v in OPTION_CHOICES.items()},
                   contact_damping_ratio=0.0, perturbation=1e-3, ramp_length_lc=0.0)


@dataclass(frozen=True)
class Numerics:
    """Discretisation and solver settings."""

    method: str = "reference"
    spacing: float = 0.004  #: a0 [m]
    dt: float | None = None  #: time step [s]; None means auto (DT_SAFETY x stability limit)
    #: lambda of Eq. 8, applied per step (paper-literal).  Exclusive with numerical_damping_rate.
    numerical_damping: float = 0.0
    #: numerical damping as a rate [1/s]: lambda = rate * dt, so the physics does not depend on dt.
    numerical_damping_rate: float = 0.0
    contact_stiffness_factor: float = 1000.0  #: k_c / k_a
    friction: float = 1.0  #: mu_f
    options: Options = field(default_factory=Options)
    #: freeze sheet at rest far behind the active fold (integrators/sleeping.py)
    sleeping: bool = False
    sleep_speed_ratio: float = 1e-9  #: at rest (stuck): speed below this x V0
    sleep_margin_lc: float = 1.0  #: resting sheet kept awake next to the moving part / l_c

    def __post_init__(self) -> None:
        from .integrators import METHODS  # late import: integrators import params

        _choice("numerics.method", self.method, tuple(METHODS))
        object.__setattr__(self, "spacing", _positive("numerics.spacing", self.spacing))
        if self.dt is not None:
            object.__setattr__(self, "dt", _positive("numerics.dt", self.dt))
        lam = _non_negative("numerics.numerical_damping", self.numerical_damping)
        if lam >= 1:
            raise ParameterError("numerics.numerical_damping", lam, "in [0, 1)")
        object.__setattr__(self, "numerical_damping", lam)
        rate = _non_negative("numerics.numerical_damping_rate", self.numerical_damping_rate)
        object.__setattr__(self, "numerical_damping_rate", rate)
        if lam > 0 and rate > 0:
            raise ParameterError("numerics.numerical_damping_rate", rate,
                                 "0 when numerics.numerical_damping is given",
                                 "give the damping per step or as a rate, not both")
        object.__setattr__(self, "contact_stiffness_factor",
                           _positive("numerics.contact_stiffness_factor",
                                     self.contact_stiffness_factor))
        object.__setattr__(self, "friction", _non_negative("numerics.friction", self.friction))
        if not isinstance(self.options, Options):
            raise ParameterError("numerics.options", self.options, "an Options object")
        if not isinstance(self.sleeping, bool):
            raise ParameterError("numerics.sleeping", self.sleeping, "true or false")
        object.__setattr__(self, "sleep_speed_ratio",
                           _positive("numerics.sleep_speed_ratio", self.sleep_speed_ratio))
        object.__setattr__(self, "sleep_margin_lc",
                           _positive("numerics.sleep_margin_lc", self.sleep_margin_lc))


@dataclass(frozen=True)
class Derived:
    """Quantities that follow from the parameters (all SI)."""

    gravitobending_length: float  #: l_c
    viscosity_scale: float  #: mu_* = rho sqrt(g H^3)
    froude: float  #: V0 / sqrt(g H)
    height_lc: float  #: H / l_c
    viscosity_ratio: float  #: mu / mu_*
    spacing_lc: float  #: a0 / l_c
    particle_mass: float  #: m = rho h a0 w
    axial_stiffness: float  #: k_a = E w h / a0
    bending_stiffness: float  #: k_b = E w h^3 / 12
    axial_damping: float  #: c_a = mu w h / a0
    contact_stiffness: float  #: k_c
    contact_damping: float  #: c_n = 2 zeta_c sqrt(k_c m)
    dt_axial: float  #: stability limit of the axial springs alone
    dt_bending: float  #: ... of the bending springs alone
    dt_contact: float  #: ... of the contact spring alone
    dt_viscous: float  #: ... of the dampers alone
    dt_stable: float  #: limit of all terms together
    dt_limiting_term: str  #: which term sets dt_stable
    max_spacing: float  #: largest a0 allowed by the 30-degree rule

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def stability_limit(mass: float, stiffness: float, damping: float) -> float:
    """Largest dt for which semi-implicit Euler is stable on the highest chain mode.

    For x'' + (C/m) x' + (K/m) x = 0 the update is stable iff K dt^2 + 2 C dt <= 4 m
    (Jury criterion on the 2x2 step matrix; docs/model.md).  K and C are the stiffness and
    damping of the highest mode seen by one particle.
    """
    if stiffness <= 0 and damping <= 0:
        return math.inf
    if stiffness <= 0:
        return 2.0 * mass / damping
    return (-damping + math.sqrt(damping**2 + 4.0 * mass * stiffness)) / stiffness


def derive(sheet: Sheet, feed: Feed, numerics: Numerics, ground: bool = True) -> Derived:
    """Derived quantities; ``ground=False`` leaves the contact term out of the dt limit."""
    a0 = numerics.spacing
    l_c = sheet.gravitobending_length
    m = sheet.density * sheet.area * a0
    k_a = sheet.youngs_modulus * sheet.area / a0
    k_b = sheet.bending_stiffness
    c_a = sheet.viscosity * sheet.area / a0
    k_c = numerics.contact_stiffness_factor * k_a
    c_n = 2.0 * numerics.options.contact_damping_ratio * math.sqrt(k_c * m)
    # Highest modes per particle (docs/model.md): the longitudinal zig-zag (stiffness
    # 4 k_a, damping 4 c_a) and the transverse zig-zag (16 k_b / a0^3, 16 c_b / a0^2, with
    # c_b = mu w h^3 / (12 a0)); on the ground the transverse one also has k_c, c_n.
    c_b = sheet.viscosity * sheet.width * sheet.thickness**3 / 12.0 / a0
    k_bend, c_bend = 16.0 * k_b / a0**3, 16.0 * c_b / a0**2
    modes = {
        "axial": stability_limit(m, 4.0 * k_a, 4.0 * c_a),
        "bending": stability_limit(m, k_bend, c_bend),
        "contact": stability_limit(m, k_bend + k_c, c_bend + c_n) if ground else math.inf,
    }
    dt_stable = min(modes.values())
    # each term alone, to say which sets the limit
    terms = {
        "axial": stability_limit(m, 4.0 * k_a, 0.0),
        "bending": stability_limit(m, k_bend, 0.0),
        "contact": stability_limit(m, k_c, c_n) if ground else math.inf,
        "viscous": min(stability_limit(m, 0.0, 4.0 * c_a), stability_limit(m, 0.0, c_bend)),
    }
    limiting = min(terms, key=terms.get)
    mu_star = sheet.density * math.sqrt(sheet.gravity * feed.height**3)
    return Derived(
        gravitobending_length=l_c,
        viscosity_scale=mu_star,
        froude=feed.speed / math.sqrt(sheet.gravity * feed.height),
        height_lc=feed.height / l_c,
        viscosity_ratio=sheet.viscosity / mu_star,
        spacing_lc=a0 / l_c,
        particle_mass=m,
        axial_stiffness=k_a,
        bending_stiffness=k_b,
        axial_damping=c_a,
        contact_stiffness=k_c,
        contact_damping=c_n,
        dt_axial=terms["axial"],
        dt_bending=terms["bending"],
        dt_contact=terms["contact"],
        dt_viscous=terms["viscous"],
        dt_stable=dt_stable,
        dt_limiting_term=limiting,
        max_spacing=MAX_BENDING_ANGLE / CURVATURE_LC * l_c,
    )


@dataclass(frozen=True)
class Run:
    """How long to run and how often to write."""

    fed_length: float | None = None  #: stop after this sheet length is fed [m]
    duration: float | None = None  #: or after this simulated time [s]
    frames: int = 400  #: frames written to the trajectory over the run
    checkpoint_seconds: float = 30.0  #: wall seconds between checkpoints
    #: "length": run the whole fed length / duration; "steady": stop earlier, as soon as
    #: ``steady_folds`` successive folds agree (the fold analysis' criterion)
    until: str = "length"
    steady_folds: int = 3

    def __post_init__(self) -> None:
        if (self.fed_length is None) == (self.duration is None):
            raise ParameterError("run.fed_length_lc", self.fed_length,
                                 "given, or run.duration given, but not both")
        if self.fed_length is not None:
            object.__setattr__(self, "fed_length", _positive("run.fed_length", self.fed_length))
        if self.duration is not None:
            object.__setattr__(self, "duration", _positive("run.duration", self.duration))
        if isinstance(self.frames, bool) or not isinstance(self.frames, int) or self.frames < 1:
            raise ParameterError("run.frames", self.frames, "an integer >= 1")
        object.__setattr__(self, "checkpoint_seconds",
                           _positive("run.checkpoint_seconds", self.checkpoint_seconds))
        _choice("run.until", self.until, ("length", "steady"))
        if (isinstance(self.steady_folds, bool) or not isinstance(self.steady_folds, int)
                or self.steady_folds < 2):
            raise ParameterError("run.steady_folds", self.steady_folds, "an integer >= 2")


@dataclass(frozen=True)
class Problem:
    """A complete fed-sheet run: the sheet, the feed, the numerics and the run length."""

    sheet: Sheet = field(default_factory=Sheet)
    feed: Feed = field(default_factory=Feed)
    numerics: Numerics = field(default_factory=Numerics)
    run: Run = field(default_factory=lambda: Run(fed_length=1.0))

    def __post_init__(self) -> None:
        d = self.derived
        if self.numerics.spacing > d.max_spacing:
            raise ParameterError(
                "numerics.spacing_lc", round(d.spacing_lc, 6),
                f"<= {d.max_spacing / d.gravitobending_length:.4g}",
                "the 30-degree rule: the bending angle per particle must stay below 30 deg "
                f"at curvatures up to {CURVATURE_LC:g}/l_c")
        if self.numerics.spacing > self.feed.height / 4:
            raise ParameterError("numerics.spacing", self.numerics.spacing,
                                 f"<= feed.height/4 = {self.feed.height / 4:.4g} m")
        from .integrators import METHODS

        method = METHODS[self.numerics.method]
        limit, why = method.max_dt(d)
        if self.numerics.dt is not None and self.numerics.dt > limit:
            raise ParameterError("numerics.dt", self.numerics.dt, f"<= {limit:.4g} s",
                                 f"{why}; use dt = \"auto\"")

    @property
    def derived(self) -> Derived:
        return derive(self.sheet, self.feed, self.numerics)

    @property
    def dt(self) -> float:
        from .integrators import METHODS

        if self.numerics.dt is not None:
            return self.numerics.dt
        return METHODS[self.numerics.method].auto_dt(self.derived)

    @property
    def step_damping(self) -> float:
        """lambda of Eq. 8 for this dt."""
        if self.numerics.numerical_damping_rate > 0:
            return min(self.numerics.numerical_damping_rate * self.dt, 0.5)
        return self.numerics.numerical_damping

    def replace(self, **sections: Any) -> "Problem":
        from dataclasses import replace

        return replace(self, **sections)

    def as_dict(self) -> dict[str, Any]:
        out = {}
        for f in fields(self):
            out[f.name] = asdict(getattr(self, f.name))
        return out
