"""``sheetfold validate elastica``, ``damped-beam``, ``slip``, ``rheology`` and ``belt``.

Each prints a table with PASS/FAIL per row (``--json``: ``{"rows": [...], ...}`` on stdout,
the table on stderr) and writes a figure into ``--out`` (default ``runs/validation``, never a
path relative to the repository: run from a clone, a default of ``docs/validation`` would
rewrite the committed figure).  A failed tolerance is reported, not an error:
the exit status is 0; bad options exit 2 through :class:`~sheetfold.params.ParameterError`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..params import ParameterError

#: where the figures go unless --out says otherwise (runs/ is where every command writes)
DEFAULT_OUT = "runs/validation"
FIGURE_NAMES = {"elastica": "elastica.png", "damped-beam": "damped_beam.png",
                "slip": "slip.png", "rheology": "rheology.png",
                "viscous-limit": "viscous_limit.png"}


def _positive(flag: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(flag, value, "a finite number > 0")
    return value


def _numbers(flag: str, values: list[str] | None, default, *, integer: bool = False,
             minimum: float = 0.0) -> list:
    """Repeatable, comma-separated list option; 'none' gives an empty list."""
    if values is None:
        return list(default)
    out: list = []
    for chunk in values:
        for tok in chunk.split(","):
            tok = tok.strip()
            if not tok:
                continue
            if tok.lower() == "none":
                continue
            try:
                v = int(tok) if integer else float(tok)
            except ValueError:
                raise ParameterError(flag, tok, "an integer" if integer else "a number") from None
            if not (math.isfinite(v) and v >= minimum):
                raise ParameterError(flag, v, f">= {minimum:g}")
            out.append(v)
    return out


def _material(parser: argparse.ArgumentParser, defaults: dict) -> None:
    g = parser.add_argument_group("material and geometry (SI)")
    g.add_argument("--youngs-modulus", type=float, default=defaults["youngs_modulus"],
                   help="E [Pa] (default %(default)g)")
    g.add_argument("--density", type=float, default=defaults["density"],
                   help="rho [kg/m^3] (default %(default)g)")
    g.add_argument("--length", type=float, default=defaults["length"],
                   help="L0 [m] (default %(default)g)")
    g.add_argument("--width", type=float, default=defaults["width"],
                   help="w [m] (default %(default)g)")
    g.add_argument("--thickness", type=float, default=defaults["thickness"],
                   help="h [m] (default %(default)g)")


def _output(parser: argparse.ArgumentParser, name: str) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print the results as JSON on stdout (the table goes to stderr)")
    parser.add_argument("--out", default=DEFAULT_OUT,
                        help=f"folder for the figure, OUT/{FIGURE_NAMES[name]} (default "
                             "%(default)s; the committed one: --out docs/validation)")
    parser.add_argument("--figure", default=None,
                        help=f"PNG to write instead of OUT/{FIGURE_NAMES[name]}")
    parser.add_argument("--no-figure", action="store_true", help="write no figure")


def register(subparsers) -> None:
    p = subparsers.add_parser("validate", help="the paper's appendix validations (B, C) and "
                              "friction on an incline (slip)",
                              description="Validations of the particle model against "
                                          "Appendices B and C of Pan, Phani & Green (2020) "
                                          "and against Coulomb friction (slip).")
    sub = p.add_subparsers(dest="validation", required=True)

    from .damped_beam import TABLE_III
    from .elastica import PAPER_PARTICLES

    e = sub.add_parser("elastica", help="Appendix B / Fig. 11: clamped film under end shortening",
                       description="Clamped-clamped extensible elastica (shooting) vs the "
                                   "particle film relaxed quasi-statically, up to self-contact.")
    _material(e, {**TABLE_III, "thickness": 0.025, "length": 1.0})
    e.add_argument("--viscosity", type=float, default=0.0,
                   help="kinematic viscosity nu = mu/rho [m^2/s] (default 0; damps the "
                        "relaxation, does not change the equilibrium)")
    e.add_argument("--particles", type=int, default=PAPER_PARTICLES,
                   help="odd number of particles (default %(default)s)")
    e.add_argument("--end-shortening", action="append", metavar="LIST",
                   help="Delta L/L0 values (comma-separated, repeatable; default 0.01, 0.02, "
                        "0.05, 0.1, 0.15, ... and one just before self-contact)")
    e.add_argument("--numerical-damping", type=float, default=0.001,
                   help="lambda per step of Eq. 8 during relaxation (default %(default)g, paper)")
    e.add_argument("--critical-multiple", type=float, default=None,
                   help="instead of --numerical-damping: damping rate in units of the "
                        "critical rate 2 omega_1 of the straight film's first mode")
    _output(e, "elastica")
    e.set_defaults(func=cmd_elastica)

    b = sub.add_parser("damped-beam", help="Appendix C / Tables II, IV: released first mode",
                       description="Simply supported Kelvin-Voigt beam released from a "
                                   "half-sine: damped frequency and damping ratio vs theory.")
    _material(b, TABLE_III)
    b.add_argument("--viscosity", action="append", metavar="LIST",
                   help="kinematic viscosity nu = mu/rho [m^2/s], comma-separated or repeated: "
                        "the Table II rows (default 0,10,2000,4000,8000)")
    b.add_argument("--particles", type=int, default=51,
                   help="particles for the Table II rows (odd, default %(default)s)")
    b.add_argument("--convergence", action="append", metavar="LIST",
                   help="particle counts of the Table IV convergence rows (default 21,51,71; "
                        "'none' for no convergence rows)")
    b.add_argument("--convergence-viscosity", type=float, default=2000.0,
                   help="nu of the convergence rows [m^2/s] (default %(default)g)")
    _output(b, "damped-beam")
    b.set_defaults(func=cmd_damped_beam)

    s = sub.add_parser("slip", help="a strip on an incline: static and kinetic friction",
                       description="A strip on an incline (gravity tilted) with mu_s = 0.6, "
                                   "mu_k = 0.4: sliding at g (sin a - mu_k cos a), sticking, "
                                   "hysteresis and stopping without creep (docs/ground.md).")
    s.add_argument("--method", action="append", metavar="LIST",
                   help="methods, comma-separated or repeated (default reference,fast)")
    _output(s, "slip")
    s.set_defaults(func=cmd_slip)
    from .rheology import LAWS, METHODS

    r = sub.add_parser("rheology", help="the viscoelastic laws against their closed forms",
                       description="Stress relaxation, creep, bending relaxation and the "
                                   "damped beam of Appendix C for each [sheet] rheology, "
                                   "and their time-step convergence (docs/rheology.md).")
    r.add_argument("--law", action="append", metavar="LIST",
                   help=f"laws (comma-separated, repeatable; default {', '.join(LAWS)})")
    r.add_argument("--method", action="append", metavar="LIST",
                   help=f"methods of the rows (default {', '.join(METHODS)})")
    r.add_argument("--no-convergence", action="store_true", help="no convergence rows")
    _output(r, "rheology")
    r.set_defaults(func=cmd_rheology)
    _viscous_limit_parser(sub)
    _register_belt(sub)


def _register_belt(sub: "argparse._SubParsersAction") -> None:
    """`validate belt`: mass conservation at U < V0, the stationary shape at U = V0."""
    t = sub.add_parser("belt", help="a moving belt: laid contour length per belt length V0/U",
                       description="The fed sheet laid onto a belt at U/V0: laid contour "
                                   "length per belt length against V0/U (docs/ground.md).")
    t.add_argument("--ratio", action="append", metavar="LIST",
                   help="belt ratios U/V0 in (0, 1) (default 0.25,0.5,0.75)")
    t.add_argument("--froude", type=float, default=0.5, help="V0/sqrt(gH) (default 0.5)")
    t.add_argument("--fed-length-lc", type=float, default=200.0,
                   help="fed length per run / l_c (default %(default)g)")
    t.add_argument("--steady-froude", action="append", metavar="LIST",
                   help="V0/sqrt(gH) of the U = V0 rows (stationary shape against the heavy "
                        "elastica; H = 3 l_c, 40 l_c fed; default 0.1; none: no such row)")
    t.add_argument("--family-start", action="append", metavar="LIST",
                   help="effective tensions T0 = T_laid - V0^2/(g l_c) (rho A g l_c) of U = V0 "
                        "rows that start on the stationary shape, at each --steady-froude "
                        "(10 l_c fed; default none)")
    t.add_argument("--json", action="store_true", help='print {"rows": [...]} on stdout')
    t.set_defaults(func=cmd_belt)


def _viscous_limit_parser(sub) -> None:
    from .viscous_limit import FED_LVG, HEIGHT_LVG, RESOLUTION_LVG, SPEEDS, TAUS

    v = sub.add_parser("viscous-limit", help="a Maxwell sheet at De << 1 folds as a viscous sheet",
                       description="Maxwell sheets at De = tau V0 / l_f <= 0.05: the fold length "
                                   "against l_vg = (E tau I V0 / (rho h w g))^(1/4), the "
                                   "exponents of V0 and tau fitted (docs/rheology.md).")
    v.add_argument("--speed", action="append", metavar="LIST",
                   help="feed speeds V0 [m/s], run at the middle tau (default "
                        f"{','.join(map(str, SPEEDS))})")
    v.add_argument("--tau", action="append", metavar="LIST",
                   help="relaxation times [s], run at the middle speed (default "
                        f"{','.join(map(str, TAUS))})")
    v.add_argument("--resolution", type=float, default=RESOLUTION_LVG,
                   help="particles per l_vg (default %(default)g; a0 <= l_f / 20 is checked)")
    v.add_argument("--fed-length", type=float, default=FED_LVG,
                   help="fed length of each run / l_vg (default %(default)g)")
    v.add_argument("--height", type=float, default=HEIGHT_LVG,
                   help="feed height / l_vg (default %(default)g)")
    _output(v, "viscous-limit")
    v.set_defaults(func=cmd_viscous_limit)


def _emit(args, result: dict, table: list[str]) -> None:
    text = "\n".join(table)
    if args.json:
        print(text, file=sys.stderr)
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(text)


def _figure_path(args) -> Path | None:
    """The figure's path, checked (and its folder made) before any work is done."""
    if args.no_figure:
        return None
    if args.figure is not None:
        path = Path(args.figure)
        if not path.parent.is_dir():
            raise ParameterError("--figure", str(path), "a path in an existing folder")
    else:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ParameterError("--out", str(out), "a folder (this is a file)")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ParameterError("--out", str(out), "a folder that can be created",
                                 e.strerror) from None
        path = out / FIGURE_NAMES[args.validation]
    return path


def _figure(path: Path | None, plot, *a) -> None:
    if path is None:
        return
    plot(*a, path)
    print(f"figure: {path}", file=sys.stderr)


def _pf(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _verdict(args, result: dict, table: list[str], figure: Path | None, plot) -> int:
    """The table's last line (all PASS or FAIL), the figure and the output; exit status 0."""
    table.append(f"all: {_pf(result['passed'])}")
    _figure(figure, plot, result)
    _emit(args, result, table)
    return 0


def cmd_elastica(args: argparse.Namespace) -> int:
    from ..params import Sheet
    from . import elastica as el

    for flag in ("youngs_modulus", "density", "length", "width", "thickness"):
        _positive("--" + flag.replace("_", "-"), getattr(args, flag))
    if not (math.isfinite(args.viscosity) and args.viscosity >= 0):
        raise ParameterError("--viscosity", args.viscosity, "a finite number >= 0 [m^2/s]")
    if args.particles < 5 or args.particles % 2 == 0:
        raise ParameterError("--particles", args.particles, "an odd integer >= 5")
    if not 0 < args.numerical_damping < 1:
        raise ParameterError("--numerical-damping", args.numerical_damping, "in (0, 1)")
    if args.critical_multiple is not None:
        _positive("--critical-multiple", args.critical_multiple)
    figure = _figure_path(args)
    loads = None
    if args.end_shortening is not None:
        loads = _numbers("--end-shortening", args.end_shortening, [])
        if not loads:
            raise ParameterError("--end-shortening", args.end_shortening, "at least one value")
    sheet = Sheet(youngs_modulus=args.youngs_modulus, thickness=args.thickness,
                  density=args.density, viscosity=args.density * args.viscosity,
                  width=args.width)
    relax = el.Relaxation(numerical_damping=args.numerical_damping,
                          critical_multiple=args.critical_multiple)

    def progress(p):
        print(f"  Delta L/L0 = {p.end_shortening:.4g}: zeta/h = {p.deflection:.6g} "
              f"({p.steps} steps{'' if p.relaxed else ', NOT RELAXED'})", file=sys.stderr)

    print(f"elastica: L0/h = {args.length / args.thickness:g}, {args.particles} particles",
          file=sys.stderr)
    result, extras = el.validate(sheet, args.length, args.particles, loads, relax,
                                 progress=progress)
    c = result["contact"]
    table = [f"Appendix B, clamped film L0/h = {result['film']['slenderness']:g}, "
             f"N = {args.particles}: critical Delta L/L0 = {result['critical_end_shortening']:.6g}, "
             f"self-contact at Delta L/L0 = {c['end_shortening']:.6f} (zeta/h = "
             f"{c['deflection']:.4f})",
             f"{'Delta L/L0':>10} {'zeta/h theory':>14} {'zeta/h sim':>11} {'error':>8} "
             f"{'vs L0-a0':>9}  result (|error| < {100 * result['tolerance']:g} %)"]
    for r in result["rows"]:
        table.append(f"{r['end_shortening']:10.4g} {r['deflection_theory']:14.5f} "
                     f"{r['deflection_sim']:11.5f} {100 * r['error']:7.3f}% "
                     f"{100 * r['error_effective_length']:8.4f}%  {_pf(r['pass'])}")
    table.append(f"max |error| = {100 * result['max_abs_error']:.3f} %: {_pf(result['pass'])}")
    _figure(figure, el.plot, result, extras)
    _emit(args, result, table)
    return 0


def cmd_damped_beam(args: argparse.Namespace) -> int:
    from . import damped_beam as db

    for flag in ("youngs_modulus", "density", "length", "width", "thickness"):
        _positive("--" + flag.replace("_", "-"), getattr(args, flag))
    beam = db.Beam(args.youngs_modulus, args.density, args.length, args.width, args.thickness)
    viscosities = _numbers("--viscosity", args.viscosity, db.TABLE_II_VISCOSITIES)
    if not viscosities:
        raise ParameterError("--viscosity", args.viscosity, "at least one value")
    convergence = _numbers("--convergence", args.convergence, db.TABLE_IV_PARTICLES,
                           integer=True, minimum=5)
    for n in [args.particles] + convergence:
        if n < 5 or n % 2 == 0:
            flag = "--particles" if n == args.particles else "--convergence"
            raise ParameterError(flag, n, "an odd integer >= 5")
    if not (math.isfinite(args.convergence_viscosity) and args.convergence_viscosity >= 0):
        raise ParameterError("--convergence-viscosity", args.convergence_viscosity, ">= 0")
    for nu in viscosities + [args.convergence_viscosity]:
        if db.theory(beam, nu).damping_ratio >= 0.9:
            raise ParameterError("--viscosity", nu,
                                 f"below {0.9 * nu / db.theory(beam, nu).damping_ratio:.4g} m^2/s",
                                 "mode 1 must be under-damped (zeta_1 < 0.9) to show peaks")
    figure = _figure_path(args)

    def progress(r):
        print(f"  nu = {r['viscosity']:g} m^2/s, N = {r['particles']}: f_d = "
              f"{r['frequency_sim_hz']:.5f} Hz, zeta_1 = {r['damping_ratio_sim']:.6f} "
              f"({r['steps']} steps, {r['wall_seconds']:.1f} s)", file=sys.stderr)

    result, runs = db.validate(beam, viscosities, args.particles, convergence,
                               args.convergence_viscosity, progress=progress)
    tol = result["tolerance"]
    head = (f"{'nu m^2/s':>9} {'N':>3} {'f_d theory':>11} {'f_d sim':>10} {'err':>8} "
            f"{'zeta theory':>12} {'zeta sim':>10} {'err':>9}  result")
    table = [f"Appendix C, Table II (N = {args.particles}); pass: |f_d error| <= "
             f"{100 * tol['frequency_relative']:g} %, |zeta error| <= "
             f"{100 * tol['damping_ratio_relative']:g} % of theory + {tol['damping_ratio_absolute']:g}",
             head]

    def line(r):
        ez = (f"{100 * r['error_damping_ratio']:8.3f}%" if r["error_damping_ratio"] is not None
              else f"{r['error_damping_ratio_abs']:9.1e}")
        return (f"{r['viscosity']:9g} {r['particles']:3d} {r['frequency_theory_hz']:11.4f} "
                f"{r['frequency_sim_hz']:10.4f} {100 * r['error_frequency']:7.3f}% "
                f"{r['damping_ratio_theory']:12.6f} {r['damping_ratio_sim']:10.6f} {ez}  "
                f"{_pf(r['pass'])}")
    table += [line(r) for r in result["rows"]]
    if result["convergence"]:
        table += [f"Table IV, convergence at nu = {args.convergence_viscosity:g} m^2/s", head]
        table += [line(r) for r in result["convergence"]]
    allrows = result["rows"] + result["convergence"]
    table.append(f"all rows: {_pf(all(r['pass'] for r in allrows))}")
    result["pass"] = all(r["pass"] for r in allrows)
    _figure(figure, db.plot, result, runs)
    _emit(args, result, table)
    return 0


def cmd_slip(args: argparse.Namespace) -> int:
    from ..timestep import METHOD_NAMES
    from . import slip

    methods = slip.METHODS
    if args.method is not None:
        methods = tuple(m.strip() for chunk in args.method for m in chunk.split(",") if m.strip())
        for m in methods or ("",):
            if m not in METHOD_NAMES:
                raise ParameterError("--method", m, "one of " + ", ".join(METHOD_NAMES))
    figure = _figure_path(args)

    def progress(r):
        print(f"  {r['method']}: tan a = {r['tan_angle']:.3g}, v0 = {r['initial_speed']:g} m/s: "
              f"a = {r['acceleration_sim']:.6g} m/s^2 (theory {r['acceleration_theory']:.6g})",
              file=sys.stderr)

    result = slip.validate(methods, progress=progress)
    tol = result["tolerance"]
    table = [f"strip on an incline (gravity tilted), mu_s = {slip.MU_S:g}, mu_k = {slip.MU_K:g}; "
             f"pass: |error| < {100 * tol['acceleration_relative']:g} %, at rest: "
             f"displacement < {tol['creep_absolute_m']:g} m",
             f"{'method':>10} {'tan a':>6} {'v0 m/s':>7} {'a theory':>10} {'a sim':>10} "
             f"{'error':>9} {'creep m':>9}  result"]
    for r in result["rows"]:
        err = f"{100 * r['error']:8.2e}%" if "error" in r else f"{'-':>9}"
        creep = f"{r['creep']:9.1e}" if "creep" in r else f"{'-':>9}"
        table.append(f"{r['method']:>10} {r['tan_angle']:6.3g} {r['initial_speed']:7g} "
                     f"{r['acceleration_theory']:10.5f} {r['acceleration_sim']:10.5f} {err} "
                     f"{creep}  {_pf(r['passed'])}")
    table.append(f"all rows: {_pf(result['passed'])}")
    _figure(figure, slip.plot, result)
    for r in result["rows"]:  # the curves are the figure's, not the result's
        del r["time"], r["position"]
    _emit(args, result, table)
    return 0


def _names(flag: str, values: list[str] | None, choices, default) -> list[str]:
    if values is None:
        return list(default)
    out = [v.strip() for chunk in values for v in chunk.split(",") if v.strip()]
    for v in out:
        if v not in choices:
            raise ParameterError(flag, v, "one of " + ", ".join(choices))
    if not out:
        raise ParameterError(flag, values, "at least one name")
    return out


def cmd_rheology(args: argparse.Namespace) -> int:
    from . import rheology as rh

    laws = _names("--law", args.law, tuple(rh.LAWS), rh.LAWS)
    methods = _names("--method", args.method, tuple(rh.METHOD_ORDER), rh.METHODS)
    figure = _figure_path(args)

    def progress(rows):
        r = rows[0]
        worst = max(abs(x["error"]) for x in rows)
        print(f"  {r['rheology']} {r['test']} {r.get('quantity', '')} ({r['method']}, "
              f"{r.get('particles', 2)} particles): largest error {100 * worst:.2g} %",
              file=sys.stderr)

    result = rh.validate(laws, methods, not args.no_convergence, progress=progress)
    table = [f"rheology: {len(result['rows'])} rows, |sim / theory - 1| <= "
             f"{100 * result['tolerance']:g} %",
             f"{'law':>13} {'test':>19} {'method':>18} {'t or f':>9} {'theory':>12} "
             f"{'sim':>12} {'error':>9}  result"]
    for r in result["rows"]:
        when = r.get("time", r.get("frequency_hz"))
        table.append(f"{r['rheology']:>13} {r['test'] + ' ' + r.get('quantity', ''):>19} "
                     f"{r['method']:>18} {when:9.4g} {r['theory']:12.6g} {r['sim']:12.6g} "
                     f"{100 * r['error']:8.4f}%  {_pf(r['passed'])}")
    for c in result["convergence"]:
        order = "exact" if c["exact"] else f"order {c['order']:.2f}"
        table.append(f"convergence {c['rheology']} {c['test']} {c['method']}: {order} "
                     f"(claimed {c['claimed_order']})  {_pf(c['passed'])}")
    return _verdict(args, result, table, figure, rh.plot)


def cmd_viscous_limit(args: argparse.Namespace) -> int:
    from . import viscous_limit as vl

    points = vl.design(tuple(_numbers("--speed", args.speed, vl.SPEEDS, minimum=1e-12)),
                       tuple(_numbers("--tau", args.tau, vl.TAUS, minimum=1e-12)))
    kw = {k: _positive(f"--{k.replace('_', '-')}", getattr(args, k))
          for k in ("resolution", "fed_length", "height")}
    figure = _figure_path(args)

    def line(r):
        return (f"V0 = {r['speed']:.4g} m/s, tau = {r['relaxation_time']:.4g} s: l_f = "
                f"{r['fold_length']:.4g} m = {r['ratio']:.3f} l_vg "
                f"({r['folds_measured']} folds), "
                f"De {r['deborah']:.3g}, V0^2/(g l_f) {r['froude2']:.3g}, a0/l_f "
                f"{r['spacing_over_fold']:.3g}, {r['cpu_s']:.0f} s CPU  "
                f"{'conditions met' if r['conditions_met'] else 'CONDITIONS NOT MET'}")

    result = vl.validate(points, progress=lambda r: print(line(r), file=sys.stderr), **kw)
    table = [line(r) for r in result["rows"]]
    f = result["fit"]
    if f is not None:
        table.append(f"fit l_f ~ V0^a tau^b: a = {f['speed_exponent']:.4f}, b = "
                     f"{f['tau_exponent']:.4f} (expected {f['expected']:g} within "
                     f"{100 * f['tolerance']:g} %), l_f = {f['prefactor']:.3f} l_vg")
    if "height_check" in result:
        h = result["height_check"]
        table.append(f"from {h['feed_height_lvg']:g} l_vg: {line(h)}; l_f changes by "
                     f"{100 * h['change']:+.2f} %")
    return _verdict(args, result, table, figure, vl.plot)


def steady_line(r: dict) -> str:
    """The table line of a U = V0 row."""
    theory = r["touchdown_offset_theory_lc"]
    return (f"U/V0 = 1, V0/sqrt(gH) = {r['froude']:.3g}: theta(s) changes by "
            f"{r['theta_change_rad']:.3g} rad over l_c/V0 (stationary: < 1e-3), laid tension "
            f"{r['laid_tension']:.3g} +- {r['laid_tension_std']:.2g}, touchdown offset "
            f"{r['touchdown_offset_sim_lc']:.3f} l_c, heavy elastica "
            + ("none at that tension" if theory is None else f"{theory:.3f} l_c")
            + f" {_pf(r['ok'])}")


def family_line(r: dict) -> str:
    """The table line of a U = V0 row started on the stationary shape."""
    return (f"U/V0 = 1, V0/sqrt(gH) = {r['froude']:.3g}, started on the shape of T0 = "
            f"{r['effective_tension_start']:.3g}: theta(s) changes by "
            f"{r['theta_change_rad']:.3g} rad over l_c/V0 (stationary: < 1e-3), touchdown "
            f"offset {r['touchdown_offset_sim_lc']:.3f} l_c (theory "
            f"{r['touchdown_offset_theory_lc']:.3f}), shape within {r['shape_error_lc']:.4f} "
            f"l_c, laid tension {r['laid_tension']:.3g} (started {r['laid_tension_start']:.3g})"
            f" {_pf(r['ok'])}")


def cmd_belt(args: argparse.Namespace) -> int:
    from . import belt, belt_steady

    ratios = _numbers("--ratio", args.ratio, (0.25, 0.5, 0.75))
    for r in ratios:
        if not 0.0 < r < 1.0:
            raise ParameterError("--ratio", r, "between 0 and 1 (exclusive)")
    froude = _positive("--froude", args.froude)
    fed = _positive("--fed-length-lc", args.fed_length_lc)

    def line(r):
        return (f"U/V0 = {r['belt_ratio']:.3g}: laid ratio {r['laid_ratio_sim']:.4f} "
                f"(V0/U = {r['laid_ratio_theory']:.4f}, {100 * r['error']:+.2f} % over "
                f"{r['belt_length_lc']:.0f} l_c of belt) {_pf(r['ok'])}")

    rows = belt.mass_conservation(tuple(ratios), froude, fed,
                                  progress=None if args.json else lambda r: print(line(r)))
    starts = _numbers("--family-start", args.family_start, (), minimum=-math.inf)
    for fr in _numbers("--steady-froude", args.steady_froude, (0.1,)):
        rows.append(belt_steady.steady_row(_positive("--steady-froude", fr)))
        if not args.json:
            print(steady_line(rows[-1]))
        for t0 in starts:
            rows.append(belt_steady.family_row(fr, t0))
            if not args.json:
                print(family_line(rows[-1]))

    def any_line(r):
        return (line(r) if r["belt_ratio"] < 1 else
                family_line(r) if r.get("start") == "family" else steady_line(r))
    if args.json:
        _emit(args, {"rows": rows, "tolerance": belt.TOLERANCE}, [any_line(r) for r in rows])
    return 0
