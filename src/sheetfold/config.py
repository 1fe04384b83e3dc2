"""Run descriptions: TOML files and ``--set section.key=value`` overrides -> :class:`Problem`.

Every key, its unit and default is in :data:`KEYS` (the README's table is made from it by
``sheetfold keys``).  Quantities that have an SI and a nondimensional form accept exactly
one of them; giving both is an error.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from .params import (OPTION_CHOICES, Feed, Numerics, Options, ParameterError, Problem, Run,
                     Sheet)

#: section -> key -> (unit, default, description)
KEYS: dict[str, dict[str, tuple[str, Any, str]]] = {
    "sheet": {
        "youngs_modulus": ("Pa", 300e6, "Young's modulus E"),
        "thickness": ("m", 100e-6, "thickness h"),
        "density": ("kg/m^3", 400.0, "density rho"),
        "viscosity": ("Pa s", 0.0, "Kelvin-Voigt viscosity mu (or viscosity_ratio)"),
        "viscosity_ratio": ("-", None, "mu / mu_*, mu_* = rho sqrt(g H^3)"),
        "width": ("m", 1.0, "width w (cancels from all results)"),
        "gravity": ("m/s^2", 9.81, "gravitational acceleration g"),
    },
    "feed": {
        "height": ("m", None, "feed height H (or height_lc)"),
        "height_lc": ("-", 9.0, "H / l_c"),
        "speed": ("m/s", None, "feed speed V0 (or froude)"),
        "froude": ("-", 0.5, "V0 / sqrt(g H)"),
    },
    "numerics": {
        "method": ("-", "reference", "time integrator: reference (the paper's), implicit-euler, "
                   "implicit-verlet, implicit-midpoint (= fast) (docs/methods.md)"),
        "dt": ("s", "auto", "time step, or \"auto\" (0.5 x the stability limit)"),
        "spacing_lc": ("-", 0.1, "particle spacing a0 / l_c (or n_particles, spacing)"),
        "n_particles": ("-", None, "initial particle count N, a0 = H / (N - 1)"),
        "spacing": ("m", None, "particle spacing a0, rounded so H / a0 is whole"),
        "numerical_damping": ("-", 0.0, "lambda of Eq. 8, per step (paper)"),
        "numerical_damping_rate": ("1/s", 0.0, "numerical damping as a rate: lambda = rate dt"),
        "contact_stiffness_factor": ("-", 1000.0, "k_c / k_a"),
        "friction": ("-", 1.0, "Coulomb friction coefficient mu_f"),
        "contact_damping_ratio": ("-", 1.0, "normal contact damping ratio (paper: 0)"),
        "perturbation": ("rad", 1e-3, "initial angle of the sheet at the ground; sign = side"),
        "ramp_length_lc": ("-", 1.0, "start = ramp: fed length of the speed ramp / l_c"),
        "sleeping": ("-", False, "freeze sheet at rest behind the active fold (docs/methods.md)"),
        "sleep_speed_ratio": ("-", 1e-9, "sleeping: stuck (at rest) below this speed / V0"),
        "sleep_margin_lc": ("-", 1.0, "sleeping: resting sheet kept awake next to the moving "
                            "part / l_c"),
        **{name: ("-", default, f"one of {', '.join(choices)} (paper: {paper})")
           for name, (choices, paper, default) in OPTION_CHOICES.items()},
    },
    "run": {
        "fed_length_lc": ("-", 20.0, "stop after this fed length / l_c (or fed_length, duration)"),
        "fed_length": ("m", None, "stop after this fed length"),
        "duration": ("s", None, "stop after this simulated time"),
        "frames": ("-", 400, "frames written to the trajectory"),
        "checkpoint_seconds": ("s", 30.0, "wall time between checkpoints"),
        "until": ("-", "length", "\"length\", or \"steady\": stop once the folds are steady "
                  "(the fed length / duration is then the cap)"),
        "steady_folds": ("-", 3, "until = steady: successive folds that must agree (5%)"),
    },
}

#: the most particles a sheet may start with (the paper's case has 91); more is a typo (a
#: spacing in the wrong unit), and would exhaust memory before the first step
MAX_PARTICLES = 1_000_000

#: groups of keys of which at most one may be given
EXCLUSIVE = [
    ("sheet", ("viscosity", "viscosity_ratio")),
    ("feed", ("height", "height_lc")),
    ("feed", ("speed", "froude")),
    ("numerics", ("spacing_lc", "n_particles", "spacing")),
    ("numerics", ("numerical_damping", "numerical_damping_rate")),
    ("run", ("fed_length_lc", "fed_length", "duration")),
]


def parse_value(text: str) -> Any:
    """A ``--set`` value: TOML syntax (numbers, booleans, quoted strings), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for item in overrides:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise ParameterError("--set", item, "of the form section.key=value")
        key, value = item.split("=", 1)
        section, name = key.strip().split(".", 1)
        out.setdefault(section, {})[name] = parse_value(value.strip())
    return out


def load(path: str | Path | None = None, overrides: list[str] | None = None) -> Problem:
    """Read a TOML run description (or none: all defaults) and apply overrides."""
    data: dict[str, Any] = {}
    if path is not None:
        try:
            data = tomllib.loads(Path(path).read_text())
        except FileNotFoundError:
            raise ParameterError("config", str(path), "an existing TOML file") from None
        except tomllib.TOMLDecodeError as e:
            raise ParameterError("config", str(path), "valid TOML", str(e)) from None
    return from_dict(apply_overrides(data, overrides or []))


def _check_keys(data: dict[str, Any]) -> None:
    for section, values in data.items():
        if section not in KEYS:
            raise ParameterError(section, values, "a section among " + ", ".join(KEYS))
        if not isinstance(values, dict):
            raise ParameterError(section, values, "a table of keys")
        for key in values:
            if key not in KEYS[section]:
                raise ParameterError(f"{section}.{key}", values[key],
                                     "a known key: " + ", ".join(KEYS[section]))
    for section, group in EXCLUSIVE:
        given = [k for k in group if k in data.get(section, {})]
        if len(given) > 1:
            raise ParameterError(f"{section}.{given[1]}", data[section][given[1]],
                                 f"absent when {section}.{given[0]} is given",
                                 "give one form of each quantity")


def _int(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(key, value, "an integer")
    return value


def from_dict(data: dict[str, Any]) -> Problem:
    """Resolve a nested dict of TOML keys (SI or nondimensional) into a Problem."""
    _check_keys(data)
    sh = dict(data.get("sheet", {}))
    fd = dict(data.get("feed", {}))
    nu = dict(data.get("numerics", {}))
    rn = dict(data.get("run", {}))
    ratio = sh.pop("viscosity_ratio", None)
    sheet = Sheet(**sh)
    l_c = sheet.gravitobending_length
    if "height" in fd:
        height = fd["height"]
    else:
        height_lc = fd.get("height_lc", KEYS["feed"]["height_lc"][1])
        Feed(height=height_lc, speed=1.0)  # validates height_lc > 0 by the same rule
        height = height_lc * l_c
    height = Feed(height=height, speed=1.0).height
    if "speed" in fd:
        speed = fd["speed"]
    else:
        froude = fd.get("froude", KEYS["feed"]["froude"][1])
        if isinstance(froude, bool) or not isinstance(froude, (int, float)) or not froude > 0:
            raise ParameterError("feed.froude", froude, "> 0")
        speed = froude * math.sqrt(sheet.gravity * height)
    feed = Feed(height=height, speed=speed)
    if ratio is not None:
        if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not ratio >= 0:
            raise ParameterError("sheet.viscosity_ratio", ratio, ">= 0")
        mu_star = sheet.density * math.sqrt(sheet.gravity * height**3)
        sheet = Sheet(**{**sh, "viscosity": ratio * mu_star})

    if "n_particles" in nu:
        n = _int("numerics.n_particles", nu.pop("n_particles"))
        if not 5 <= n <= MAX_PARTICLES:
            raise ParameterError("numerics.n_particles", n, f">= 5 and <= {MAX_PARTICLES}")
    else:
        if "spacing" in nu:
            key, a0 = "numerics.spacing", nu.pop("spacing")
            if isinstance(a0, bool) or not isinstance(a0, (int, float)) or not a0 > 0:
                raise ParameterError("numerics.spacing", a0, "> 0")
        else:
            key, slc = "numerics.spacing_lc", nu.pop("spacing_lc", KEYS["numerics"]["spacing_lc"][1])
            if isinstance(slc, bool) or not isinstance(slc, (int, float)) or not slc > 0:
                raise ParameterError("numerics.spacing_lc", slc, "> 0")
            a0 = slc * l_c
        # checked before int(): H / a0 can be inf, and a huge chain would only fail later
        # allocating its arrays
        if not height / a0 <= MAX_PARTICLES:
            raise ParameterError(key, a0 if key == "numerics.spacing" else slc,
                                 f"at most {MAX_PARTICLES} particles over the feed height",
                                 f"feed.height / a0 = {height / a0:.3g}")
        n = max(5, int(round(height / a0)) + 1)
    spacing = height / (n - 1)
    dt = nu.pop("dt", "auto")
    if dt == "auto":
        dt = None
    elif isinstance(dt, str):
        raise ParameterError("numerics.dt", dt, "a number of seconds or \"auto\"")
    option_names = {f.name for f in fields(Options)}
    opts = Options(**{k: nu.pop(k) for k in list(nu) if k in option_names})
    numerics = Numerics(spacing=spacing, dt=dt, options=opts, **nu)

    if "duration" in rn:
        run = Run(duration=rn.pop("duration"), **rn)
    else:
        if "fed_length" in rn:
            fed = rn.pop("fed_length")
        else:
            flc = rn.pop("fed_length_lc", KEYS["run"]["fed_length_lc"][1])
            if isinstance(flc, bool) or not isinstance(flc, (int, float)) or not flc > 0:
                raise ParameterError("run.fed_length_lc", flc, "> 0")
            fed = flc * l_c
        if "frames" in rn:
            _int("run.frames", rn["frames"])
        run = Run(fed_length=fed, **rn)
    return _checked(spacing, sheet=sheet, feed=feed, numerics=numerics, run=run)


#: the key behind each term of the stability limit (``Derived.dt_limiting_term``)
_DT_TERM_KEYS = {"axial": "sheet.youngs_modulus", "bending": "sheet.youngs_modulus",
                 "contact": "numerics.contact_stiffness_factor", "viscous": "sheet.viscosity"}


def _checked(spacing: float, **parts: Any) -> Problem:
    """Build the Problem, refusing values each valid alone whose combination leaves floating
    point (found by the fuzz tests: a 1e-300 m feed height makes k_b/a0^3 divide by zero, a
    1e20 Pa s viscosity an automatic dt of 0, which would never advance)."""
    try:
        problem = Problem(**parts)
        dt, d = problem.dt, problem.derived
    except (ZeroDivisionError, OverflowError) as e:
        raise ParameterError("numerics.spacing", spacing, "a particle spacing for which the "
                             "chain's stiffnesses are finite numbers",
                             f"it follows from feed.height and the spacing keys; {e}") from None
    if not (math.isfinite(dt) and dt > 0):
        key = _DT_TERM_KEYS.get(d.dt_limiting_term, "numerics.dt")
        section, name = key.split(".")
        value = getattr(getattr(problem, section), name, None)
        raise ParameterError(key, value, "a value for which the time step is a number > 0",
                             f"the {d.dt_limiting_term} stability limit gives dt = {dt!r} s")
    return problem


def to_dict(problem: Problem) -> dict[str, Any]:
    """The problem as SI TOML keys; ``from_dict(to_dict(p)) == p``."""
    d = problem.as_dict()
    num = dict(d["numerics"])
    opts = num.pop("options")
    num.pop("spacing")
    num["n_particles"] = int(round(problem.feed.height / problem.numerics.spacing)) + 1
    num["dt"] = "auto" if num["dt"] is None else num["dt"]
    num.pop("numerical_damping_rate" if num["numerical_damping_rate"] == 0 else "numerical_damping")
    num.update(opts)
    run = {k: v for k, v in d["run"].items() if v is not None}
    return {"sheet": d["sheet"], "feed": d["feed"], "numerics": num, "run": run}


def from_saved(d: dict[str, Any]) -> Problem:
    """Rebuild exactly the Problem saved as ``problem.as_dict()`` (config.json of a run)."""
    num = dict(d["numerics"])
    num["options"] = Options(**num["options"])
    return Problem(sheet=Sheet(**d["sheet"]), feed=Feed(**d["feed"]),
                   numerics=Numerics(**num), run=Run(**d["run"]))
