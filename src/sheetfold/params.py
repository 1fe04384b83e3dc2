"""What a sheet is: physical, feeding and numerical parameters as validated, immutable objects.

The fields of Sheet, Feed, Numerics (with Options) and Run are the keys of the TOML sections
of the same names, each declared once with :func:`sheetfold.keys.key` (default, unit,
meaning, alternative forms).  A quantity with an SI and a nondimensional form takes either;
:class:`Problem` resolves every section to SI (:func:`resolve`).  Each dataclass validates
itself on construction and raises :class:`ParameterError` naming the key, the value and the
valid range, so a bad input is refused before any work starts.

Nondimensional groups of Pan, Phani & Green (2020):

* ``l_c = (EI / (rho h w g))**(1/3)``  gravito-bending length
* ``H / l_c``                          feed height
* ``V0 / sqrt(g H)``                   Froude number
* ``mu / mu_*`` with ``mu_* = rho sqrt(g H^3)``  viscosity ratio
* ``a0 / l_c``                         particle spacing
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Callable

from . import keys
from .checks import (ParameterError, _choice, _integer, _non_negative,  # noqa: F401 (re-exported)
                     _number, _positive)
from .keys import key, nested

from .forces import rheology, self_contact
from .forces.air import Air
from .forces.contact import Ground
from .forces.contact import resolved as ground_resolved
from .forces.friction import MODELS as FRICTION_MODELS
from .model import stability_limit
from .timestep import DT_SAFETY, METHOD_NAMES, RULES, auto_dt, max_dt  # noqa: F401 (DT_SAFETY: re-exported)

#: Largest bending angle per particle the paper allows (Appendix B: gamma_0 - gamma_i < 30 deg).
MAX_BENDING_ANGLE = math.radians(30.0)
#: Largest curvature met in the paper's folds, in units of 1/l_c.  Measured on our runs
#: (docs/model.md, "Resolution"): the tightest loops (point contact, l_f ~ 2 l_c) reach
#: kappa l_c ~ 3; we keep a margin of 4/3.  The a-priori spacing limit is
#: MAX_BENDING_ANGLE / CURVATURE_LC, the run also monitors the real angle.
CURVATURE_LC = 4.0


def _settle_forms(section: Any, name: str) -> None:
    """Keep the one member of each group of alternative keys that was given, setting the
    others absent; with none given the defaults stand.  Called by each section on
    construction, so Python and TOML input obey the same rule."""
    declared = keys.section_keys(type(section))
    for group in keys.groups(type(section)):
        given = [k for k in group if keys.is_given(declared[k], getattr(section, k))]
        if len(given) > 1:
            raise ParameterError(f"{name}.{given[1]}", getattr(section, given[1]),
                                 f"absent when {name}.{given[0]} is given",
                                 "give one form of each quantity")
        if given:
            for k in group:
                if k != given[0]:
                    object.__setattr__(section, k, keys.absent(declared[k]))
        elif all(keys.is_absent(declared[k], getattr(section, k)) for k in group) and any(
                keys.has_default_form(declared[k]) for k in group):
            raise ParameterError(f"{name}.{group[0]}", getattr(section, group[0]),
                                 "given, or one of " + ", ".join(f"{name}.{k}" for k in group[1:]))


def _set(section: Any, name: str, check: Callable[[str, Any], Any], *attrs: str) -> None:
    """Validate (and normalise) attributes; None passes where a key may be absent."""
    optional = keys.optional(type(section))
    for attr in attrs:
        value = getattr(section, attr)
        if value is not None or attr not in optional:
            object.__setattr__(section, attr, check(f"{name}.{attr}", value))


@dataclass(frozen=True, kw_only=True)
class Sheet(self_contact.SelfContactKeys):
    """Material and geometry of the sheet (a Kelvin-Voigt solid, or the viscoelastic law of
    ``rheology``: :mod:`sheetfold.forces.rheology`, docs/rheology.md)."""

    youngs_modulus: float = key(300e6, "Pa", "Young's modulus E")
    thickness: float = key(100e-6, "m", "thickness h")
    density: float = key(400.0, "kg/m^3", "density rho")
    #: None while given as viscosity_ratio (resolved against the feed height by Problem)
    viscosity: float | None = key(0.0, "Pa s", "Kelvin-Voigt viscosity mu")
    viscosity_ratio: float | None = key(None, "-", "mu / mu_*, mu_* = rho sqrt(g H^3)",
                                        form_of="viscosity")
    #: cancels from every result, kept for forces in newtons
    width: float = key(1.0, "m", "width w (cancels from all results)")
    gravity: float = key(9.81, "m/s^2", "gravitational acceleration g")
    rheology: str = key("kelvin-voigt", "-", "kelvin-voigt (the paper), maxwell, zener or prony "
                        "(docs/rheology.md); youngs_modulus is the instantaneous modulus")
    relaxation_time: float | None = key(None, "s", "maxwell, zener: the arm's relaxation time tau")
    long_term_modulus: float | None = key(None, "Pa", "zener, prony: equilibrium modulus E_inf")
    prony: Any = key(None, "-", "prony: [[E_1 (Pa), tau_1 (s)], ...], up to 4 terms, "
                     "long_term_modulus + sum E_i = youngs_modulus")

    def __post_init__(self) -> None:
        _settle_forms(self, "sheet")
        _set(self, "sheet", _positive, "youngs_modulus", "thickness", "density", "width",
             "gravity")
        _set(self, "sheet", _non_negative, "viscosity", "viscosity_ratio")
        rheology.check(self)
        self_contact.check(self)

    def resolved(self, feed: "Feed") -> "Sheet":
        """mu from mu / mu_*, which needs the (resolved) feed height."""
        if self.viscosity_ratio is None:
            return self
        return dataclasses.replace(
            self, viscosity=self.viscosity_ratio * self.viscosity_scale(feed.height),
            viscosity_ratio=None)

    def viscosity_scale(self, height: float) -> float:
        """mu_* = rho sqrt(g H^3) [Pa s], the paper's viscosity scale for feed height H."""
        return self.density * math.sqrt(self.gravity * height**3)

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


@dataclass(frozen=True, kw_only=True)
class Feed:
    """Where the sheet comes from: feed point at (0, height), moving down at speed.

    ``Feed()`` is the paper's dynamic case in its nondimensional form (H = 9 l_c,
    V0 = 0.5 sqrt(g H)): its SI values (None until then) follow from the sheet, in a
    :class:`Problem` or by :meth:`resolved`.
    """

    height: float | None = key(None, "m", "feed height H")
    height_lc: float | None = key(9.0, "-", "H / l_c", form_of="height")
    speed: float | None = key(None, "m/s", "feed speed V0")
    froude: float | None = key(0.5, "-", "V0 / sqrt(g H)", form_of="speed")
    angle: float = key(0.0, "rad", "feed direction from the vertical, towards +x (the "
                       "start-up sheet hangs vertically; docs/ground.md)")
    carriage_speed: float = key(0.0, "m/s", "the feed point moves along +x at this speed "
                                "(ramped with the feed; docs/ground.md)")
    carriage_amplitude: float = key(0.0, "m", "the feed point swings along x: x = A sin(2 pi "
                                    "t / carriage_period), ramped with the feed")
    carriage_period: float = key(1.0, "s", "period of the feed point's swing")

    def __post_init__(self) -> None:
        _settle_forms(self, "feed")
        _set(self, "feed", _positive, "height", "height_lc", "speed", "froude",
             "carriage_period")
        _set(self, "feed", _non_negative, "carriage_speed", "carriage_amplitude")
        angle = _number("feed.angle", self.angle)
        if not abs(angle) < 0.5 * math.pi:
            raise ParameterError("feed.angle", angle, "between -pi/2 and pi/2 rad (exclusive)",
                                 "the feed must point downwards")
        object.__setattr__(self, "angle", angle)

    def resolved(self, sheet: Sheet) -> "Feed":
        """The SI feed: H from H / l_c, V0 from the Froude number, for this sheet."""
        height = self.height
        if self.height_lc is not None:
            height = self.height_lc * sheet.gravitobending_length
        speed = self.speed
        if self.froude is not None:
            speed = self.froude * math.sqrt(sheet.gravity * height)
        return dataclasses.replace(self, height=height, speed=speed, height_lc=None,
                                   froude=None)


#: The feed handed to derive() for a chain that is not fed (``integrate``, the validations):
#: the SI values ``Feed()`` had before its defaults became the TOML ones.  The implicit
#: methods' dt rule reads V0 from it (a0 / (40 V0)), so it stays as it was: free-chain
#: runs are unchanged.
FREE_CHAIN_FEED = Feed(height=0.36, speed=0.94)


#: Named options for every point the paper leaves open (see docs/model.md and docs/paper-notes.md).
#: Each maps to (choices, paper-literal value, default value).  All are fields of Options
#: but friction_model, a key of [ground] (forces/contact.py's Ground).
OPTION_CHOICES: dict[str, tuple[tuple[str, ...], str, str]] = {
    # Eq. 3-5 literally (lever a0(1+eps_i) resp. a0 for both arms) or the exact gradient of
    # E_b = k_b theta^2 / (2 a0) (and of the matching Rayleigh function): conservative, torque free.
    "bending_form": (("gradient", "paper"), "paper", "gradient"),
    # Static friction: exact stick (tangential velocity cancelled when |f_t| <= mu_s f_c) or the
    # paper-literal kinetic law f = -mu |f_c| sign(v_t) (docs/ground.md).
    "friction_model": (FRICTION_MODELS, "kinetic", "stick"),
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


def _option(name: str) -> Any:
    choices, paper, default = OPTION_CHOICES[name]
    return key(default, "-", f"one of {', '.join(choices)} (paper: {paper})")


@dataclass(frozen=True, kw_only=True)
class Options:
    #: Symmetry breaking: initial tilt of the sheet; its sign picks the first fold's side.
    perturbation: float = key(1e-3, "rad",
                              "initial angle of the sheet at the ground; sign = side")
    #: With start = "ramp": fed length over which the feed speed rises to V0, in units of l_c.
    ramp_length_lc: float = key(1.0, "-", "start = ramp: fed length of the speed ramp / l_c")
    bending_form: str = _option("bending_form")
    feed_boundary: str = _option("feed_boundary")
    insertion: str = _option("insertion")
    start: str = _option("start")

    def __post_init__(self) -> None:
        for name in _OWN_OPTIONS:
            _choice(f"numerics.{name}", getattr(self, name), OPTION_CHOICES[name][0])
        p = _number("numerics.perturbation", self.perturbation)
        if abs(p) > 0.5:
            raise ParameterError("numerics.perturbation", p, "between -0.5 and 0.5 rad")
        object.__setattr__(self, "perturbation", p)
        object.__setattr__(self, "ramp_length_lc",
                           _non_negative("numerics.ramp_length_lc", self.ramp_length_lc))

    @classmethod
    def paper(cls) -> "Options":
        """The paper-literal setting of every open point of [numerics] (the ground's:
        ``Ground(friction_model="kinetic", contact_damping_ratio=0)``)."""
        return cls(**{k: OPTION_CHOICES[k][1] for k in _OWN_OPTIONS}, perturbation=1e-3,
                   ramp_length_lc=0.0)


#: the options that are fields of Options
_OWN_OPTIONS = tuple(k for k in OPTION_CHOICES if k != "friction_model")


#: dt = "auto" (TOML) is None (Python)
AUTO = "auto"
#: fewest particles of a fed sheet (n_particles, and the floor of spacing rounding)
MIN_PARTICLES = 5


@dataclass(frozen=True, kw_only=True)
class Numerics:
    """Discretisation and solver settings.

    The spacing is given as ``spacing_lc`` (default), ``n_particles`` or ``spacing``; a
    :class:`Problem` resolves it to ``spacing`` [m], rounded so that H / a0 is whole.
    """

    method: str = key("reference", "-",
                      "time integrator: reference (the paper's), implicit-euler, "
                      "implicit-verlet, implicit-midpoint (= fast) (docs/methods.md); "
                      "quasistatic: a path of equilibria (docs/quasistatic.md)")
    #: the text is the methods' own rules' (timestep.RULES)
    dt: float | None = key(
        None, "s", f"time step, or \"{AUTO}\": {RULES['reference'].describe()} (reference); "
        f"the implicit methods take {RULES['implicit-euler'].describe()}", none_means=AUTO)
    spacing_lc: float | None = key(0.1, "-", "particle spacing a0 / l_c", form_of="spacing")
    n_particles: int | None = key(None, "-", "initial particle count N, a0 = H / (N - 1)",
                                  form_of="spacing")
    spacing: float | None = key(None, "m", "particle spacing a0, rounded so H / a0 is whole")
    #: lambda of Eq. 8, applied per step (paper-literal).
    numerical_damping: float = key(0.0, "-", "lambda of Eq. 8, per step, as in the paper",
                                   excludes=("numerical_damping_rate",), absent=0.0)
    #: numerical damping as a rate: lambda = rate * dt, so the physics does not depend on dt.
    numerical_damping_rate: float = key(0.0, "1/s",
                                        "numerical damping as a rate: lambda = rate dt",
                                        absent=0.0)
    options: Options = nested(Options)
    #: freeze sheet at rest far behind the active fold (integrators/sleeping.py)
    sleeping: bool = key(False, "-",
                         "freeze sheet at rest behind the active fold (docs/methods.md)")
    sleep_speed_ratio: float = key(1e-9, "-",
                                   "sleeping: stuck (at rest) below this speed / V0")
    sleep_margin_lc: float = key(1.0, "-", "sleeping: resting sheet kept awake next to the "
                                 "moving part / l_c")

    def __post_init__(self) -> None:
        _settle_forms(self, "numerics")
        _choice("numerics.method", self.method, METHOD_NAMES)
        _set(self, "numerics", _positive, "spacing", "spacing_lc")
        if self.n_particles is not None:
            _integer("numerics.n_particles", self.n_particles, MIN_PARTICLES)
        if self.dt == AUTO:
            object.__setattr__(self, "dt", None)
        elif isinstance(self.dt, str):
            raise ParameterError("numerics.dt", self.dt, f"a number of seconds or \"{AUTO}\"")
        _set(self, "numerics", _positive, "dt")
        lam = _non_negative("numerics.numerical_damping", self.numerical_damping)
        if lam >= 1:
            raise ParameterError("numerics.numerical_damping", lam, "in [0, 1)")
        object.__setattr__(self, "numerical_damping", lam)
        _set(self, "numerics", _non_negative, "numerical_damping_rate")
        _set(self, "numerics", _positive, "sleep_speed_ratio", "sleep_margin_lc")
        if not isinstance(self.options, Options):
            raise ParameterError("numerics.options", self.options, "an Options object")
        if not isinstance(self.sleeping, bool):
            raise ParameterError("numerics.sleeping", self.sleeping, "true or false")

    def resolved(self, sheet: Sheet, feed: Feed) -> "Numerics":
        """The spacing in metres for this (resolved) feed, rounded so H / a0 is whole."""
        height = feed.height
        if self.n_particles is not None:
            n = self.n_particles
            if n > MAX_PARTICLES:
                raise ParameterError("numerics.n_particles", n, f"<= {MAX_PARTICLES}")
        else:
            key, value, a0 = "numerics.spacing", self.spacing, self.spacing
            if self.spacing_lc is not None:
                key, value = "numerics.spacing_lc", self.spacing_lc
                a0 = self.spacing_lc * sheet.gravitobending_length
            # checked before int(): H / a0 can be inf, and a huge chain would only fail
            # later, allocating its arrays (found by the fuzz tests)
            if not height / a0 <= MAX_PARTICLES:
                raise ParameterError(key, value,
                                     f"at most {MAX_PARTICLES} particles over the feed height",
                                     f"feed.height / a0 = {height / a0:.3g}")
            n = max(MIN_PARTICLES, int(round(height / a0)) + 1)
        return dataclasses.replace(self, spacing=height / (n - 1), spacing_lc=None,
                                   n_particles=None)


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
    dt_self_contact: float  #: ... of self-contact's explicit kick (inf without it)
    dt_stable: float  #: limit of all terms together
    dt_limiting_term: str  #: which term sets dt_stable
    max_spacing: float  #: largest a0 allowed by the 30-degree rule

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def derive(sheet: Sheet, feed: Feed, numerics: Numerics, ground: bool = True,
           surface: Ground | None = None) -> Derived:
    """Derived quantities; ``ground=False`` leaves the contact term out of the dt limit;
    ``surface``: the [ground] section (default ``Ground()``).

    The constants are the force modules' own (:func:`sheetfold.model.build`); the stability
    limit is that of the model's stiffest mode (docs/model.md): the longitudinal zig-zag
    (4 k_a, 4 c_a), the transverse one (16 k_b / a0^3, 16 c_b / a0^2) and, on the ground,
    the transverse one with k_c and c_n too.
    """
    from .forces import axial, contact
    from .model import Setup, build

    a0 = numerics.spacing
    l_c = sheet.gravitobending_length
    setup = Setup(sheet, numerics, a0, ground=ground, gravity=True, surface=surface or Ground())
    model = build(setup)
    ka = model.constants(axial)
    # the contact's constants are reported even for a chain without ground
    kc = model.constants(contact) or contact.constants(dataclasses.replace(setup, ground=True))
    m = model.mass
    dt_stable = model.dt_limit()
    k_bend, c_bend = model.mode("across", "anywhere")
    # the instantaneous stiffnesses (of E: a viscoelastic law's arms are in the modes)
    k_along = model.mode("along", "anywhere")[0]
    # each term alone, to say which sets the limit
    terms = {
        "axial": stability_limit(m, k_along, 0.0),
        "bending": stability_limit(m, k_bend, 0.0),
        "contact": stability_limit(m, kc.k_c, kc.c_n) if ground else math.inf,
        "viscous": min(stability_limit(m, 0.0, 4.0 * ka.c_a), stability_limit(m, 0.0, c_bend)),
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
        axial_stiffness=0.25 * k_along,
        bending_stiffness=sheet.bending_stiffness,
        axial_damping=ka.c_a,
        contact_stiffness=kc.k_c,
        contact_damping=kc.c_n,
        dt_axial=terms["axial"],
        dt_bending=terms["bending"],
        dt_contact=terms["contact"],
        dt_viscous=terms["viscous"],
        dt_self_contact=self_contact.kick_dt_limit(model.constants(self_contact), m),
        dt_stable=dt_stable,
        dt_limiting_term=limiting,
        max_spacing=MAX_BENDING_ANGLE / CURVATURE_LC * l_c,
    )


@dataclass(frozen=True, kw_only=True)
class Run:
    """How long to run and how often to write.

    The stop is ``fed_length_lc`` (default), ``fed_length`` [m] or ``duration`` [s]; a
    :class:`Problem` resolves ``fed_length_lc`` to ``fed_length``.
    """

    fed_length_lc: float | None = key(20.0, "-", "stop after this fed length / l_c",
                                      form_of="fed_length")
    fed_length: float | None = key(None, "m", "stop after this fed length",
                                   excludes=("duration",))
    duration: float | None = key(None, "s", "stop after this simulated time")
    frames: int = key(400, "-", "frames written to the trajectory")
    checkpoint_seconds: float = key(30.0, "s", "wall time between checkpoints")
    #: "length": run the whole fed length / duration; "steady": stop earlier, as soon as
    #: ``steady_folds`` successive folds agree (the fold analysis' criterion)
    until: str = key("length", "-", "\"length\", or \"steady\": stop once the folds are steady "
                     "(the fed length / duration is then the cap)")
    steady_folds: int = key(3, "-", "until = steady: successive folds that must agree (5%)")

    def __post_init__(self) -> None:
        _settle_forms(self, "run")
        _set(self, "run", _positive, "fed_length_lc", "fed_length", "duration",
             "checkpoint_seconds")
        _integer("run.frames", self.frames, 1)
        _choice("run.until", self.until, ("length", "steady"))
        _integer("run.steady_folds", self.steady_folds, 2)

    def resolved(self, sheet: Sheet) -> "Run":
        """The fed length in metres for this sheet."""
        if self.fed_length_lc is None:
            return self
        return dataclasses.replace(
            self, fed_length=self.fed_length_lc * sheet.gravitobending_length,
            fed_length_lc=None)


def resolve(sheet: Sheet, feed: Feed, numerics: Numerics,
            run: Run) -> tuple[Sheet, Feed, Numerics, Run]:
    """The SI values of every key given in another form: the one path from input to a
    :class:`Problem`, taken by ``Problem(...)`` and so by ``config.load``."""
    feed = feed.resolved(sheet)  # l_c and g do not depend on the forms resolved after it
    sheet = sheet.resolved(feed)
    return sheet, feed, numerics.resolved(sheet, feed), run.resolved(sheet)


#: The most particles a sheet may start with (the paper's case has 91); more is a typo (a
#: spacing in the wrong unit), and would exhaust memory before the first step.
MAX_PARTICLES = 1_000_000

#: Sections added after the paper's four: written to config.json and the case ids only when
#: they differ from their defaults (which are the paper's model), so earlier ids still hold.
OPTIONAL_SECTIONS = ("air",)
#: Keys added to the paper's sections later, written (like the optional sections) only when
#: they differ from their defaults, which are the paper's model.
LATER_KEYS = {"sheet": tuple(keys.section_keys(self_contact.SelfContactKeys)),
              "feed": ("angle", "carriage_speed", "carriage_amplitude", "carriage_period"),
              "ground": ("belt_speed", "keep_length_lc")}


@dataclass(frozen=True)
class Problem:
    """A complete fed-sheet run: the sheet, the feed, the numerics and the run length.

    Each section may be given in any of its keys' forms (``Feed(froude=1.0)``); the Problem
    holds them resolved to SI (:func:`resolve`), so ``Problem()`` is the problem of an empty
    TOML file and ``problem.feed.height`` is in metres.
    """

    sheet: Sheet = field(default_factory=Sheet)
    feed: Feed = field(default_factory=Feed)
    numerics: Numerics = field(default_factory=Numerics)
    run: Run = field(default_factory=Run)
    air: Air = field(default_factory=Air)  #: still air around the sheet (default: none)
    ground: Ground = field(default_factory=Ground)  #: the surface: contact and friction

    def __post_init__(self) -> None:
        sections = resolve(self.sheet, self.feed, self.numerics, self.run)
        for f, section in zip(fields(self), sections):
            object.__setattr__(self, f.name, section)
        object.__setattr__(self, "ground", ground_resolved(self.ground, self.feed.speed))
        d = self.derived
        if self.numerics.spacing > d.max_spacing:
            raise ParameterError(
                "numerics.spacing_lc", round(d.spacing_lc, 6),
                f"<= {d.max_spacing / d.gravitobending_length:.4g}",
                "the 30-degree rule: the bending angle per particle must stay below 30 deg "
                f"at curvatures up to {CURVATURE_LC:g}/l_c")
        limit, why = max_dt(self.numerics.method, d)
        if self.numerics.dt is not None and self.numerics.dt > limit:
            raise ParameterError("numerics.dt", self.numerics.dt, f"<= {limit:.4g} s",
                                 f"{why}; use dt = \"auto\"")
        # the feed inserts at most one particle a step (feeding.insert_if_due); a faster
        # feed would also size the run's arrays beyond memory (found by the fuzz tests)
        if not self.feed.speed * self.dt < self.numerics.spacing:
            raise ParameterError("feed.speed", self.feed.speed,
                                 f"< a0 / dt = {self.numerics.spacing / self.dt:.4g} m/s",
                                 "the feed may pass at most one particle spacing a step")

    @functools.cached_property
    def derived(self) -> Derived:
        """(Computed once: the problem is frozen, and deriving builds its model.)"""
        return derive(self.sheet, self.feed, self.numerics, surface=self.ground)

    @property
    def dt(self) -> float:
        if self.numerics.dt is not None:
            return self.numerics.dt
        return auto_dt(self.numerics.method, self.derived)

    @property
    def step_damping(self) -> float:
        """lambda of Eq. 8 for this dt."""
        if self.numerics.numerical_damping_rate > 0:
            return min(self.numerics.numerical_damping_rate * self.dt, 0.5)
        return self.numerics.numerical_damping

    def replace(self, **sections: Any) -> "Problem":
        """The problem with these sections replaced; the others keep their SI values (a new
        sheet does not move a feed given as height_lc: pass ``feed=Feed(height_lc=...)``)."""
        from dataclasses import replace

        return replace(self, **sections)

    def as_dict(self) -> dict[str, Any]:
        """The resolved sections, SI keys only (what config.json and the case ids hold)."""
        out = {}
        for f in fields(self):
            section = getattr(self, f.name)
            if f.name in OPTIONAL_SECTIONS and section == f.default_factory():
                continue  # left out at its default: the ids of earlier runs stay valid
            later = {k: f_.default for k, f_ in keys.section_keys(type(section)).items()
                     if k in LATER_KEYS.get(f.name, ())}
            out[f.name] = {k: v for k, v in asdict(section).items()
                           if k not in keys.forms(type(section))
                           and not (k in later and v == later[k])}
        if self.sheet.rheology == "kelvin-voigt":  # the paper's law: the ids stay as they were
            for name in rheology.KEYS:
                del out["sheet"][name]
        return out
