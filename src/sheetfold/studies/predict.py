"""``sheetfold predict``: l_f, w_f, h_f and the morphology in milliseconds, from the fitted laws.

    sheetfold predict [CONFIG.toml] [--set section.key=value ...] [--results DIR] [--json]

The sheet and speed are given with the run keys (``sheetfold keys``: SI or the paper's
groups).  Nothing is simulated: the answer comes from the results of ``sheetfold
reproduce`` in ``--results`` (default ``results/``):

* ``speed-sweep.json`` (required): the simulated steady l_f(V0) per viscosity and the
  inertial law Eq. 13 with phi(mu);
* ``geometry.json`` (required): Eq. 15 (w_f = p l_f + q), Eq. 14 (h_f = m l_f + n below
  l_fc), the line-contact plateau of h_f, and l_fc;
* ``phase-diagram.json`` (optional): the simulated V_c(mu), reported beside Eq. 16;
* ``quasistatic.json`` (optional): the quasistatic first fold, reported in the
  gravitational regime.

The fold length, by regime (``V0^2/(g l_f)``, Eq. 11, decides which):

* **inertial** (``V0^2/(g l_f) >= `` the fit's threshold): Eq. 13, ``l_f/l_c = phi(mu)/Fr``
  with phi interpolated linearly over mu/mu_* between the fitted viscosities;
* **gravitational / inertio-gravitational** (inside the simulated speeds): the simulated
  curves, interpolated in (log Fr, log l_f) along each curve and linearly over mu/mu_*
  between curves;
* below the slowest simulated speed: the slowest point's l_f (the gravitational plateau),
  with a warning.

Then w_f from Eq. 15, h_f from Eq. 14 below l_fc or the plateau above, morphology "point"
below l_fc.  Every answer states the regime and the validity range (the simulated Fr and
mu/mu_*, H = 9 l_c) and warns when asked outside it.  No fits: exit status 2 and a message
naming the missing file.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..params import ParameterError
from . import fits, paper

DEFAULT_RESULTS = "results"
REQUIRED = ("speed-sweep", "geometry")
OPTIONAL = ("phase-diagram", "quasistatic")


class MissingFits(Exception):
    """A results file the prediction needs is missing or has no fits."""


def load_fits(results: Path | str = DEFAULT_RESULTS) -> dict[str, Any]:
    """The JSONs of ``reproduce`` that predict uses; :class:`MissingFits` names what is missing."""
    results = Path(results)
    out: dict[str, Any] = {}
    for name in REQUIRED + OPTIONAL:
        path = results / f"{name}.json"
        if not path.exists():
            if name in REQUIRED:
                raise MissingFits(f"no fits: {path} is missing (run `sheetfold reproduce {name}`"
                                  f"{' --out ' + str(results) if str(results) != DEFAULT_RESULTS else ''}"
                                  "); predict never invents coefficients")
            continue
        try:
            out[name] = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise MissingFits(f"{path} is not valid JSON: {e}") from None
    sweep, geo = out["speed-sweep"], out["geometry"]
    if not any(r.get("phi") for r in sweep.get("phi", [])):
        raise MissingFits(f"{results / 'speed-sweep.json'} has no fitted phi(mu)")
    for k in ("p", "q", "critical_fold_length_lc"):
        if geo.get(k) is None:
            raise MissingFits(f"{results / 'geometry.json'} has no {k}")
    return out


def _curve_value(points: list[tuple[float, float]], fr: float) -> float | None:
    """log-log interpolation of l_f(Fr) along one simulated curve (None outside it)."""
    pts = sorted(points)
    xs = np.log([p[0] for p in pts])
    ys = np.log([p[1] for p in pts])
    x = math.log(fr)
    if x < xs[0] - 1e-12 or x > xs[-1] + 1e-12:
        return None
    return float(math.exp(np.interp(x, xs, ys)))


def _between(table: list[tuple[float, Any]], mu: float) -> list[tuple[float, Any, float]]:
    """The one or two entries of (mu_i, value) bracketing mu with their weights (clamped)."""
    table = sorted(table, key=lambda t: t[0])
    ms = [t[0] for t in table]
    if mu <= ms[0]:
        return [(table[0][0], table[0][1], 1.0)]
    if mu >= ms[-1]:
        return [(table[-1][0], table[-1][1], 1.0)]
    j = int(np.searchsorted(ms, mu))
    (m0, v0), (m1, v1) = table[j - 1], table[j]
    w = (mu - m0) / (m1 - m0)
    return [(m0, v0, 1.0 - w), (m1, v1, w)]


def _fold_length(fr: float, mu: float, phi: float, fr_inertial: float,
                 curves: list, froude_range: tuple[float | None, float | None],
                 warnings: list[str]) -> tuple[float, str]:
    """l_f / l_c and where it comes from: Eq. 13 in the inertial regime, else the simulated
    l_f(V0) curves (a warning appended where Fr is outside the simulated speeds)."""
    fr_lo, fr_hi = froude_range
    if fr >= fr_inertial:
        if fr_hi is not None and fr > fr_hi * (1 + 1e-9):
            warnings.append(f"Fr = {fr:.4g} is above the fastest simulated speed ({fr_hi:g}): "
                            "Eq. 13 extrapolated")
        return phi / fr, "Eq. 13 (inertial law) with phi(mu) interpolated over mu/mu_*"
    vals = []
    for m, pts, w in _between(curves, mu):
        v = _curve_value(pts, fr)
        if v is None:
            lo = min(p[0] for p in pts)
            if fr < lo:
                v = min(pts)[1]
            else:
                v = phi / fr
        vals.append((v, w))
    lf = float(math.exp(sum(w * math.log(v) for v, w in vals)))
    source = "simulated l_f(V0) curves, interpolated (log-log along Fr, linear over mu/mu_*)"
    if fr_lo is not None and fr < fr_lo * (1 - 1e-9):
        warnings.append(f"Fr = {fr:.4g} is below the slowest simulated speed ({fr_lo:g}): "
                        "l_f held at the gravitational-regime value of the slowest run")
        source = "gravitational plateau: the slowest simulated run"
    return lf, source


def _simulated_critical_froude(phase: dict[str, Any] | None, mu: float) -> float | None:
    """V_c / sqrt(gH) of the phase diagram's bisections, interpolated over mu/mu_*."""
    tab = [(r["viscosity_ratio"], r["critical_froude_sim"]) for r in (phase or {}).get("rows", [])
           if r.get("critical_froude_sim")]
    return sum(w * v for _, v, w in _between(tab, mu)) if tab else None


def predict(problem, fitted: dict[str, Any]) -> dict[str, Any]:
    """The prediction for a resolved :class:`~sheetfold.params.Problem` from ``load_fits``."""
    t0 = time.perf_counter()
    d = problem.derived
    fr, mu, h_lc = d.froude, d.viscosity_ratio, d.height_lc
    l_c = d.gravitobending_length
    sweep, geo = fitted["speed-sweep"], fitted["geometry"]
    ratio_thr = (sweep.get("settings") or {}).get("inertial_ratio", 10.0)
    warnings: list[str] = []
    curves = []
    for cv in sweep.get("curves", []):
        pts = [(p["froude"], p["fold_length_lc"]) for p in cv["points"]
               if p.get("fold_length_lc")]
        if len(pts) >= 2:
            curves.append((cv["viscosity_ratio"], pts))
    phis = [(r["viscosity_ratio"], r) for r in sweep["phi"] if r.get("phi")]
    mus = [m for m, _ in curves] or [m for m, _ in phis]
    fr_all = [p[0] for _, pts in curves for p in pts]
    fr_lo, fr_hi = (min(fr_all), max(fr_all)) if fr_all else (None, None)
    validity = {"froude": [fr_lo, fr_hi], "viscosity_ratio": [min(mus), max(mus)],
                "height_lc": (sweep.get("settings") or {}).get("height_lc", paper.HEIGHT_LC)}
    if not (min(mus) - 1e-9 <= mu <= max(mus) + 1e-9):
        warnings.append(f"mu/mu_* = {mu:.4g} is outside the simulated viscosities "
                        f"[{min(mus):g}, {max(mus):g}]: phi(mu) and the curves are held at the "
                        "nearest one")
    if abs(h_lc - validity["height_lc"]) > 1e-6 * validity["height_lc"]:
        warnings.append(f"H/l_c = {h_lc:.4g}: every fit is at H = {validity['height_lc']:g} l_c "
                        "(the paper: H does not matter once H >> l_c, but Fr and mu_* are "
                        "defined with H)")
    phi, phi_inside = fits.interp_phi(mu, [(m, r["phi"]) for m, r in phis])
    # the start of the inertial regime: interpolated between viscosities
    fr_inertial = sum(w * r["froude_min"] for _, r, w in _between(phis, mu))
    lf, source = _fold_length(fr, mu, phi, fr_inertial, curves, (fr_lo, fr_hi), warnings)
    inertia = fits.inertia_ratio(fr, lf, h_lc)
    if inertia >= ratio_thr:
        regime = "inertial"
    elif inertia < 0.1:
        regime = "gravitational"
    else:
        regime = "inertio-gravitational"
    lfc = geo["critical_fold_length_lc"]
    wf = geo["p"] * lf + geo["q"]
    if lf < lfc and geo.get("m") is not None:
        hf = geo["m"] * lf + geo["n"]
        h_source = "Eq. 14 (point contact)"
    else:
        hf = geo.get("height_plateau_lc") or paper.HEIGHT_PLATEAU_LC
        h_source = "line-contact plateau"
    morphology = "point" if lf < lfc else "line"
    eq16 = phi / lfc
    out: dict[str, Any] = {
        "input": {"froude": fr, "viscosity_ratio": mu, "height_lc": h_lc, "l_c": l_c,
                  "speed": problem.feed.speed, "viscosity": problem.sheet.viscosity},
        "regime": regime, "inertia_ratio": inertia,
        "fold_length_lc": lf, "fold_width_lc": wf, "fold_height_lc": hf,
        "fold_length": lf * l_c, "fold_width": wf * l_c, "fold_height": hf * l_c,
        "morphology": morphology, "phi": phi, "phi_inside_fit": phi_inside,
        "critical_fold_length_lc": lfc, "critical_froude_eq16": eq16,
        "sources": {"fold_length": source, "fold_width": "Eq. 15", "fold_height": h_source,
                    "morphology": f"point if l_f < l_fc = {lfc:.3g} l_c"},
        "validity": validity, "inertial_from_froude": fr_inertial, "warnings": warnings,
    }
    vc = _simulated_critical_froude(fitted.get("phase-diagram"), mu)
    if vc is not None:
        out["critical_froude_sim"] = vc
        sim_morph = "point" if fr > vc else "line"
        if sim_morph != morphology:
            warnings.append(f"the simulated phase boundary (V_c/sqrt(gH) = {vc:.3g}) gives "
                            f"{sim_morph} contact: near the transition")
    qs = fitted.get("quasistatic")
    if qs and regime == "gravitational" and qs.get("fold_width_lc"):
        out["quasistatic_first_fold"] = {"fold_width_lc": qs["fold_width_lc"],
                                         "fold_height_lc": qs["fold_height_lc"]}
    out["elapsed_ms"] = 1e3 * (time.perf_counter() - t0)
    return out


def text(res: dict[str, Any]) -> str:
    i = res["input"]
    lines = [
        f"sheet: l_c = {1e3 * i['l_c']:.4g} mm, H = {i['height_lc']:.4g} l_c, "
        f"V0 = {i['speed']:.4g} m/s (Fr = V0/sqrt(gH) = {i['froude']:.4g}), "
        f"mu = {i['viscosity']:.4g} Pa s (mu/mu_* = {i['viscosity_ratio']:.4g})",
        f"regime: {res['regime']} (V0^2/(g l_f) = {res['inertia_ratio']:.3g})",
        f"l_f = {res['fold_length_lc']:.3f} l_c = {1e3 * res['fold_length']:.4g} mm   "
        f"[{res['sources']['fold_length']}]",
        f"w_f = {res['fold_width_lc']:.3f} l_c = {1e3 * res['fold_width']:.4g} mm   [Eq. 15]",
        f"h_f = {res['fold_height_lc']:.3f} l_c = {1e3 * res['fold_height']:.4g} mm   "
        f"[{res['sources']['fold_height']}]",
        f"morphology: {res['morphology']} contact (l_fc = {res['critical_fold_length_lc']:.3f} "
        f"l_c; V_c/sqrt(gH) = {res['critical_froude_eq16']:.3g} by Eq. 16"
        + (f", {res['critical_froude_sim']:.3g} simulated" if "critical_froude_sim" in res else "")
        + ")",
        f"phi(mu) = {res['phi']:.4g}; valid for Fr in [{res['validity']['froude'][0]:g}, "
        f"{res['validity']['froude'][1]:g}], mu/mu_* in [{res['validity']['viscosity_ratio'][0]:g}, "
        f"{res['validity']['viscosity_ratio'][1]:g}], H = {res['validity']['height_lc']:g} l_c; "
        f"inertial law from Fr = {res['inertial_from_froude']:.3g}",
    ]
    for w in res["warnings"]:
        lines.append(f"warning: {w}")
    lines.append(f"({res['elapsed_ms']:.2f} ms)")
    return "\n".join(lines)


def cmd(args: argparse.Namespace) -> int:
    from .. import config

    try:
        fitted = load_fits(args.results)
    except MissingFits as e:
        print(f"sheetfold predict: {e}", file=sys.stderr)
        return 2
    problem = config.load(args.config, args.set)
    res = predict(problem, fitted)
    res["results"] = str(args.results)
    if args.json:
        json.dump(res, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(text(res))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("predict", help="fold size and morphology from the fitted laws "
                              "(instant; needs `sheetfold reproduce` results)",
                              description=__doc__.splitlines()[0])
    p.add_argument("config", nargs="?", help="run TOML for the sheet and speed (optional)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="sheet and feed keys, as for `sheetfold run` (repeatable)")
    p.add_argument("--results", default=DEFAULT_RESULTS,
                   help="folder of the reproduce JSONs (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the answer as JSON")
    p.set_defaults(func=cmd)


__all__ = ["MissingFits", "load_fits", "predict", "ParameterError"]
