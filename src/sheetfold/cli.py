"""The ``sheetfold`` command line: run, resume, plot, animate, validate, keys.

Bad input exits with status 2 and a one-line message naming the key, its value and the
valid range; an unstable run exits with status 3 after saving what it had; Ctrl-C exits
with 130 leaving readable outputs and a checkpoint for ``--resume``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

from . import __version__
from .params import ParameterError

#: modules that add subcommands: each has ``register(subparsers)``
COMMAND_MODULES = [
    "sheetfold.plotting",
    "sheetfold.validation.cli",
    "sheetfold.sweep.cli",
    "sheetfold.studies.options",
    "sheetfold.studies.reproduce",
    "sheetfold.studies.predict",
]


def _print_summary(summary: dict) -> None:
    d = summary.get("derived", {})
    st = summary.get("stats", {})
    e = summary.get("energy", {})
    lines = [
        f"status: {summary.get('status')}  ({summary.get('message')})",
        f"l_c = {d.get('gravitobending_length', float('nan')):.5g} m, H/l_c = "
        f"{d.get('height_lc', float('nan')):.4g}, V0/sqrt(gH) = {d.get('froude', float('nan')):.4g}, "
        f"mu/mu_* = {d.get('viscosity_ratio', float('nan')):.4g}, a0/l_c = {d.get('spacing_lc', float('nan')):.4g}",
        f"k_a = {d.get('axial_stiffness', 0):.4g} N/m, k_b = {d.get('bending_stiffness', 0):.4g} N m^2, "
        f"c_a = {d.get('axial_damping', 0):.4g} N s/m, k_c = {d.get('contact_stiffness', 0):.4g} N/m, "
        f"m = {d.get('particle_mass', 0):.4g} kg",
        f"dt = {st.get('dt', 0):.4g} s (stable limit {d.get('dt_stable', 0):.4g} s, set by the "
        f"{d.get('dt_limiting_term')} term; axial {d.get('dt_axial', 0):.3g}, contact "
        f"{d.get('dt_contact', 0):.3g}, viscous {d.get('dt_viscous', 0):.3g})",
        f"simulated {st.get('simulated_seconds', 0):.4g} s in {st.get('wall_seconds', 0):.4g} wall s, "
        f"{st.get('steps', 0)} steps, {st.get('ns_per_particle_step', 0):.3g} ns/particle-step, "
        f"{st.get('n_particles', 0)} particles, max bending angle "
        f"{st.get('max_bending_angle_deg', 0):.3g} deg",
        f"energy: stored {e.get('stored_total', 0):.4g} J, input {e.get('input_total', 0):.4g} J, "
        f"dissipated {e.get('dissipated_total', 0):.4g} J, budget residual {e.get('residual', 0):.3g} J",
        f"touchdowns: {summary.get('folds', {}).get('touchdowns')}",
    ]
    steady = summary.get("steady")
    if steady:
        lines.append("steady folds: " + json.dumps(steady))
    for w in summary.get("warnings", []):
        lines.append("warning: " + w)
    print("\n".join(lines))


def cmd_run(args: argparse.Namespace) -> int:
    from . import config
    from .simulation import UnstableRunError, simulate
    from .io import CONFIG

    out = Path(args.out)
    if args.resume:
        if not (out / CONFIG).exists():
            raise ParameterError("--resume", str(out), "a run folder with config.json")
        problem = config.from_saved(json.loads((out / CONFIG).read_text()))
    else:
        if args.config is None:
            raise ParameterError("CONFIG", None, "a TOML file (or --resume DIR)")
        problem = config.load(args.config, args.set)
    if not args.quiet:
        print(f"sheetfold {__version__}: running to {out}", file=sys.stderr)
    analyse = _analyser()
    try:
        result = simulate(problem, out, progress=not args.quiet, resume=args.resume,
                                   analyse=analyse)
    except UnstableRunError as e:
        print(f"sheetfold: run stopped, unstable: {e}", file=sys.stderr)
        print(f"sheetfold: the trajectory up to then is in {out}", file=sys.stderr)
        return 3
    if not args.quiet:
        _print_summary(result.summary)
    if result.status == "interrupted":
        print(f"sheetfold: interrupted; resume with: sheetfold run --resume {out}", file=sys.stderr)
        return 130
    return 0


def _analyser():
    """The fold analysis hook, when the analysis module provides one."""
    try:
        mod = importlib.import_module("sheetfold.analysis.folds")
    except ImportError:
        return None
    return getattr(mod, "summarise_run", None)


def cmd_keys(args: argparse.Namespace) -> int:
    from .config import KEYS

    if not sys.stdout.isatty():  # e.g. piped into head: exit quietly when the pipe closes
        import signal

        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    print("| key | unit | default | meaning |\n|---|---|---|---|")
    for section, keys in KEYS.items():
        for key, (unit, default, text) in keys.items():
            d = "-" if default is None else f"`{default}`"
            print(f"| `[{section}] {key}` | {unit} | {d} | {text} |")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sheetfold", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"sheetfold {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a fed-sheet simulation from a TOML file")
    p.add_argument("config", nargs="?", help="run description (TOML)")
    p.add_argument("--out", default=None, help="output folder (default: runs/<config name>)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a key (repeatable)")
    p.add_argument("--resume", action="store_true",
                   help="continue the interrupted run in --out (or the given folder)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("keys", help="print the table of configuration keys")
    p.set_defaults(func=cmd_keys)
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "run" and args.out is None:
        if args.config is None:
            parser.error("run needs CONFIG or --resume with --out")
        args.out = str(Path(args.config) if args.resume else Path("runs") / Path(args.config).stem)
    try:
        return args.func(args)
    except ParameterError as e:
        print(f"sheetfold: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sheetfold: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
