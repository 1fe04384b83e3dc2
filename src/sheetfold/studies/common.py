"""What every study uses: the method choice, the fed-sheet run dict, dt, and the comparison rows.

The study modules (``quasistatic``, ``dynamic``, ...) build their cases from :func:`sim_base`
and write their paper-vs-ours rows with :func:`compare`; nothing here runs a simulation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import config
from ..params import ParameterError
from . import paper

DEFAULT_OUT = "results"  #: where a study writes NAME.json and NAME.png
DEFAULT_CACHE = "runs/reproduce"  #: where the studies' simulation cases live
PRESETS = ("full", "quick")

#: the paper-like sheet of examples/dynamic.toml (Table I, docs/paper-notes.md): l_c = 39.9 mm
SHEET = {"youngs_modulus": 300e6, "thickness": 100e-6, "density": 400.0}

#: The integrator of ``method = "auto"``.  The studies were run with implicit-verlet: it
#: agrees with the reference on the dynamic case within 2 % (results/dynamic.json checks
#: it), it costs the same per step as implicit-midpoint (= ``fast``, docs/methods.md) and
#: is stable up to twice the step, which the coarse ``quick`` preset needs.
STUDY_METHOD = "implicit-verlet"


def resolve_method(requested: str) -> str:
    """``auto``: :data:`STUDY_METHOD` when the package has it, else the paper's reference."""
    from ..integrators import METHODS

    if requested == "auto":
        return STUDY_METHOD if STUDY_METHOD in METHODS else "reference"
    if requested not in METHODS:
        raise ParameterError("method", requested, "auto or one of " + ", ".join(METHODS))
    return requested


def method_info(requested: str) -> dict[str, Any]:
    """The method a study asked for, the one it used and what that one is (study JSON)."""
    from ..integrators import METHODS

    used = resolve_method(requested)
    return {"requested": requested, "used": used, "implementation": METHODS[used].name,
            "available": sorted(METHODS)}


def tidy(v: float, digits: int = 4) -> float:
    """Round to ``digits`` significant digits (stable case ids, readable settings)."""
    return float(f"{float(v):.{digits}g}")


def rel(ours: float | None, theirs: float | None) -> float | None:
    """``ours / theirs - 1``, or None where either is missing (or theirs is 0)."""
    if ours is None or theirs is None or theirs == 0:
        return None
    return ours / theirs - 1.0


def compare(quantity: str, ours: Any, theirs: Any, note: str = "", *, target: str = "",
            passed: bool | None = None) -> dict[str, Any]:
    """One row of the paper-vs-ours table."""
    numbers = isinstance(ours, (int, float)) and isinstance(theirs, (int, float))
    return {"quantity": quantity, "paper": theirs, "ours": ours,
            "difference": ours - theirs if numbers else None,
            "relative_difference": rel(ours, theirs) if numbers else None,
            "target": target, "pass": passed, "note": note}


def round_shape(pos: np.ndarray, l_c: float) -> list[list[float]]:
    """A sheet's positions in units of l_c, rounded for the study JSON (the figures' shapes)."""
    p = np.asarray(pos) / l_c
    return [[round(float(x), 4), round(float(y), 4)] for x, y in p]


def as_number(v: Any) -> float | None:
    """A ``cases.csv`` cell as a float; None where it is empty, not a number or NaN."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(v) else v


# ----------------------------------------------------------------------------- dt

def auto_dt(run: dict[str, Any]) -> float:
    """``Problem.dt`` of ``run`` with ``numerics.dt = "auto"``: the method's automatic step."""
    probe = dict(run)
    probe["numerics"] = {**run["numerics"], "dt": "auto"}
    return config.from_dict(probe).dt


def fixed_dt(run: dict[str, Any], dt_factor: float = 1.0) -> float:
    """``dt_factor`` x the automatic step as a number, rounded to 6 digits so that the cases'
    ids (hashes of their configuration) stay those of the cached cases."""
    return tidy(dt_factor * auto_dt(run), 6)


def dt_for(run: dict[str, Any], dt_factor: float) -> float | str:
    """``numerics.dt`` for ``dt_factor`` x the automatic step (``"auto"`` for 1)."""
    return "auto" if dt_factor == 1 else fixed_dt(run, dt_factor)


# ----------------------------------------------------------------------------- runs

def sim_base(s: dict[str, Any], *, froude: float | None = None,
             viscosity_ratio: float | None = None, fed_length_lc: float | None = None,
             frames: int | None = None) -> dict[str, Any]:
    """The run dict of a fed-sheet case from a study's settings (paper sheet by default)."""
    run = {
        "sheet": {"youngs_modulus": s.get("youngs_modulus", SHEET["youngs_modulus"]),
                  "thickness": s.get("thickness", SHEET["thickness"]),
                  "density": s.get("density", SHEET["density"]), "width": 1.0,
                  "viscosity_ratio": s.get("viscosity_ratio", 0.0)
                  if viscosity_ratio is None else viscosity_ratio},
        "feed": {"height_lc": s.get("height_lc", paper.HEIGHT_LC),
                 "froude": s.get("froude") if froude is None else froude},
        "numerics": {"method": resolve_method(s.get("method", "auto")), "dt": "auto",
                     "spacing_lc": s.get("spacing_lc", 0.1),
                     "contact_stiffness_factor": s.get("contact_stiffness_factor", 1000.0),
                     "numerical_damping": 0.0},
        "run": {"fed_length_lc": s.get("fed_length_lc") if fed_length_lc is None
                else fed_length_lc,
                "frames": int(s.get("frames", 400) if frames is None else frames)},
    }
    if s.get("until", "length") == "steady":
        run["run"]["until"] = "steady"
        run["run"]["steady_folds"] = int(s.get("steady_folds", 3))
    return run
