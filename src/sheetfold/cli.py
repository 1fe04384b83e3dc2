"""The ``sheetfold`` command line: run, resume, plot, animate, validate, keys.

Bad input (a key, an output folder, an unusable checkpoint) exits with status 2 and a
one-line message naming it; an unstable run exits with status 3 after saving what it had;
a write failure during a run exits with 4 naming the path; Ctrl-C, SIGTERM and SIGHUP exit
with 130, 143 and 129 leaving readable outputs and a checkpoint for ``--resume``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import warnings
from pathlib import Path

from . import __version__
from .io import CheckpointError, CheckpointWarning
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
        "no time step: a path of equilibria (frames at fed length / V0; docs/quasistatic.md)"
        if "quasistatic" in summary else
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
    if summary.get("laid_pattern"):
        from .analysis.laid_pattern import describe

        lines.append(describe(summary["laid_pattern"]))
    for w in summary.get("warnings", []):
        lines.append("warning: " + w)
    print("\n".join(lines))


#: exit status of a run stopped by a write failure (``3`` is "unstable")
EXIT_OUTPUT_ERROR = 4


def _existing_run(out: Path, problem) -> str | None:
    """What ``--out`` already holds: None (no run), "same" (this configuration; it
    stopped before completing), "completed" / "unstable" (this configuration, finished)
    or "different" (another run: refuse unless --force).  Bad input if it is a file."""
    from . import io

    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a folder", "it is a file; name a folder")
    if not any((out / name).exists() for name in io.RUN_FILES):
        return None
    try:
        saved = json.loads((out / io.CONFIG).read_text())
    except (OSError, ValueError):
        return "different"  # run files without a readable configuration: not knowably ours
    if saved != json.loads(json.dumps(problem.as_dict())):
        return "different"
    try:
        status = json.loads((out / io.SUMMARY).read_text()).get("status")
    except (OSError, ValueError):
        status = None
    return status if status in ("completed", "unstable") else "same"


def cmd_run(args: argparse.Namespace) -> int:
    from . import config, io
    from .simulation import UnstableRunError, simulate, stop_on_signals

    out = Path(args.out)
    resume = args.resume
    if resume:
        try:
            saved = json.loads((out / io.CONFIG).read_text())
        except FileNotFoundError:
            raise ParameterError("--resume", str(out), "a run folder with config.json") from None
        except (OSError, ValueError) as e:
            raise ParameterError("--resume", str(out), "a run folder with a readable "
                                 "config.json", f"{out / io.CONFIG}: {e}") from None
        problem = config.from_saved(saved)
    else:
        if args.config is None:
            raise ParameterError("CONFIG", None, "a TOML file (or --resume DIR)")
        problem = config.load(args.config, args.set)
        held = _existing_run(out, problem)
        if held is not None and args.force:
            try:
                io.remove_files(out, io.RUN_FILES)
            except io.OutputError as e:
                raise ParameterError("--force", str(out), "a run folder that can be replaced",
                                     str(e)) from None
        elif held == "different":
            raise ParameterError("--out", str(out), "a folder without another run",
                                 "it holds a run of a different configuration: add --force to "
                                 f"replace it, or continue it with: sheetfold run --resume {out}")
        elif held in ("completed", "unstable"):
            print(f"sheetfold: {out} already holds this run ({held}); nothing to do (add "
                  "--force to run it again)", file=sys.stderr)
            return 0 if held == "completed" else 3
        elif held == "same":
            print(f"sheetfold: {out} holds this run, not finished: resuming it",
                  file=sys.stderr)
            resume = True
    if not args.quiet:
        print(f"sheetfold {__version__}: running to {out}", file=sys.stderr)
    analyse = _analyser()
    try:
        with stop_on_signals() as stop:
            result = simulate(problem, out, progress=not args.quiet, resume=resume,
                              analyse=analyse)
            signum = stop.signum
    except UnstableRunError as e:
        print(f"sheetfold: run stopped, unstable: {e}", file=sys.stderr)
        print(f"sheetfold: the trajectory up to then is in {out}", file=sys.stderr)
        return 3
    except io.OutputError as e:
        print(f"sheetfold: output error: {e}; what was written before it is kept, readable, "
              f"in {out} (resume with: sheetfold run --resume {out})", file=sys.stderr)
        return EXIT_OUTPUT_ERROR
    if not args.quiet:
        _print_summary(result.summary)
    if result.status == "interrupted":
        print(f"sheetfold: interrupted; resume with: sheetfold run --resume {out}", file=sys.stderr)
        return 128 + signum if signum else 130  # the shell's convention: 130, 143, 129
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
    p.add_argument("--force", action="store_true",
                   help="replace the run --out holds (by default a different run is refused)")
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


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"sheetfold: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "run" and args.out is None:
        if args.config is None:
            parser.error("run needs CONFIG or --resume with --out")
        args.out = str(Path(args.config) if args.resume else Path("runs") / Path(args.config).stem)
    if args.command == "run" and args.resume and args.force:
        parser.error("--force starts the run again; --resume continues it: give one")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", CheckpointWarning)
            warnings.showwarning = _show_warning
            return args.func(args)
    except (ParameterError, CheckpointError) as e:
        print(f"sheetfold: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sheetfold: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
