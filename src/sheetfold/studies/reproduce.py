"""``sheetfold reproduce``: the paper's studies, each a function of settings recorded in its JSON.

    sheetfold reproduce NAME [NAME ...]    # or --all
        [--out DIR]            # DIR/NAME.json + DIR/NAME.png (default results/)
        [--cache DIR]          # where the simulation cases live (default runs/reproduce)
        [--preset full|quick]  # full: the settings of REPRODUCTION.md; quick: tiny, for tests
        [--set KEY=VALUE ...]  # a study setting (TOML value), or NAME.KEY=VALUE for one study
        [--method M]           # = --set method=M (auto: STUDY_METHOD, implicit-verlet)
        [--workers N]          # case processes (default 1)
        [--dry-run]            # list each study's cases, done or not, and the estimated time
    sheetfold reproduce --list             # the studies and their settings
    sheetfold reproduce --table [--out DIR]  # REPRODUCTION.md's tables from DIR/*.json (markdown)

Studies (``registry.STUDIES``, one module each): ``validation`` (Appendices B, C),
``quasistatic`` (Figs. 2-3), ``dynamic`` (Figs. 4-5), ``speed-sweep`` (Fig. 6, Eq. 13),
``geometry`` (Fig. 7, Eqs. 14-15), ``phase-diagram`` (Fig. 8, Eq. 16), ``convergence``
(a0/2 and dt/2 on two cases).  docs/studies.md: the layout and how to add a study.

Every simulation runs as a case of the sweep engine (``sheetfold.sweep``) in
``CACHE/<study>-<part>/``, all sharing ``CACHE/cases/`` (cases are identified by a hash of
their resolved configuration and the package version), so a study run again, or another
study that needs the same run, recomputes nothing; an interrupted ``reproduce`` resumes from
the cases' checkpoints (:mod:`.cases`).  A study's JSON holds its settings (defaults + preset
+ ``--set``), the method, a0 and dt of every case, the numbers, the comparison with the
paper, and the run's bookkeeping under ``run_info``: cases run / skipped, the run's wall
time, and the cases the study ran itself with the sum of their simulation wall times
(``case_wall_seconds``: its compute time from scratch, finished cases not recomputed).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from .. import __version__, config
from ..interrupts import exit_status, interrupts
from ..params import ParameterError
from .cases import own_case_time
from .common import DEFAULT_CACHE, DEFAULT_OUT, PRESETS, STUDY_METHOD, method_info, \
    resolve_method
from .registry import ORDER, STUDIES
from .study import Context, Override, resolve_settings
from .tables import all_tables

#: cost model of the reference kernel for --dry-run estimates (measured: 14-19 ns)
NS_PER_PARTICLE_STEP = {"reference": 16.0, "fast": 120.0, "implicit-euler": 120.0,
                        "implicit-midpoint": 150.0}


# ----------------------------------------------------------------------------- running

def run_study(name: str, *, out: Path | str = DEFAULT_OUT, cache: Path | str = DEFAULT_CACHE,
              preset: str = "full", overrides: list[Override] | None = None,
              workers: int = 1, progress: bool = True, command: str | None = None,
              figure: bool = True) -> dict[str, Any]:
    """Run one study; write ``out/NAME.json`` (and ``out/NAME.png``); return the result."""
    from ..io import write_json_atomic

    study = STUDIES[name]
    out, cache = Path(out), Path(cache)
    overrides = list(overrides or [])
    settings = resolve_settings(study, preset, overrides)
    ctx = Context(study, settings, out, cache, workers, progress, overrides, preset)
    t0 = time.perf_counter()
    result = study.run(ctx)
    wall = time.perf_counter() - t0
    doc = {"study": name, "title": study.title, "paper_figures": study.figures,
           "command": command or f"sheetfold reproduce {name}" + (
               f" --preset {preset}" if preset != "full" else ""),
           "preset": preset, "settings": settings,
           "settings_changed": {k: v for k, v in settings.items() if study.defaults.get(k) != v},
           "method": method_info(settings.get("method", "auto")) if "method" in settings
           else None, **result,
           "run_info": {"sheetfold_version": __version__, "wall_seconds": wall,
                        "cases": len(ctx.ids),
                        "cases_ran": sum(v == "ran" for v in ctx.ids.values()),
                        "cases_skipped": sum(v == "skipped" for v in ctx.ids.values()),
                        "cases_failed": sum(v == "failed" for v in ctx.ids.values()),
                        **own_case_time(ctx.cache, ctx.owner, name),
                        "cache": str(cache),
                        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}}
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / f"{name}.json", doc)
    if figure:
        study.plot(doc, out / f"{name}.png")
    return doc


def estimate_seconds(run: dict[str, Any], ns: float | None = None) -> float:
    """Kernel wall time of a run from the cost model (particle-steps x ns): an upper bound
    for ``until = "steady"`` (the cap is assumed)."""
    from ..feeding import duration_for_fed_length

    p = config.from_dict(run)
    r = p.run
    t_end = r.duration if r.duration is not None else duration_for_fed_length(p, r.fed_length)
    steps = t_end / p.dt
    a0 = p.numerics.spacing
    n0 = p.feed.height / a0 + 1
    fed = r.fed_length if r.fed_length is not None else p.feed.speed * t_end
    if ns is None:
        ns = NS_PER_PARTICLE_STEP.get(p.numerics.method, 120.0)
    return steps * (n0 + 0.5 * fed / a0) * ns * 1e-9


def dry_run(name: str, *, cache: Path | str = DEFAULT_CACHE, preset: str = "full",
            overrides: list[Override] | None = None, ns: float | None = None,
            out: Path | str = DEFAULT_OUT) -> dict[str, Any]:
    """The cases a study needs, whether each is finished, and the estimated kernel time."""
    from ..sweep.cases import Task, case_dir, is_finished, read_record

    study = STUDIES[name]
    ctx = Context(study, resolve_settings(study, preset, list(overrides or [])), Path(out),
                  Path(cache), 1, False, list(overrides or []), preset, dry=True)
    if name != "validation":
        study.run(ctx)
    rows = []
    seen = set()
    for k, (part, run) in enumerate(ctx.planned):
        t = Task.make(run, {}, {})
        if "(estimated)" in part:
            t.id = f"estimate-{k}"
        if t.id in seen:
            continue
        seen.add(t.id)
        done = is_finished(read_record(case_dir(Path(cache), t.id)))
        p = config.from_dict(run)
        rows.append({"part": part, "id": t.id, "done": done, "method": p.numerics.method,
                     "froude": round(p.derived.froude, 4),
                     "viscosity_ratio": round(p.derived.viscosity_ratio, 4),
                     "spacing_lc": round(p.derived.spacing_lc, 4), "dt": p.dt,
                     "fed_length_lc": round(p.run.fed_length / p.derived.gravitobending_length, 2)
                     if p.run.fed_length else None, "until": p.run.until,
                     "estimate_seconds": estimate_seconds(run, ns)})
    todo = sum(r["estimate_seconds"] for r in rows if not r["done"])
    return {"study": name, "cases": rows, "n_cases": len(rows),
            "n_done": sum(r["done"] for r in rows), "estimate_seconds_left": todo,
            "ns_per_particle_step": ns or NS_PER_PARTICLE_STEP}


# ----------------------------------------------------------------------------- command line

def parse_set(items: list[str]) -> list[Override]:
    """``--set [STUDY.]KEY=VALUE`` items as overrides (values parsed as TOML)."""
    out = []
    for item in items:
        if "=" not in item:
            raise ParameterError("--set", item, "KEY=VALUE or STUDY.KEY=VALUE")
        key, value = item.split("=", 1)
        key = key.strip()
        target = None
        if "." in key:
            target, key = key.split(".", 1)
            if target not in STUDIES:
                raise ParameterError("--set", item, "STUDY.KEY=VALUE with STUDY one of "
                                     + ", ".join(STUDIES))
        out.append((target, key, config.parse_value(value.strip())))
    return out


def _print_list() -> None:
    for name, st in STUDIES.items():
        print(f"{name}: {st.title} ({st.figures})")
        for k, v in st.defaults.items():
            q = f"   [quick: {json.dumps(st.quick[k])}]" if k in st.quick else ""
            print(f"    {k} = {json.dumps(v)}{q}")


def _checked(args: argparse.Namespace) -> tuple[list[str], list[Override]]:
    """The studies to run and the overrides, refused (ParameterError: exit 2) when any
    argument names no study, preset or setting."""
    names = ORDER if args.all else args.names
    if not names:
        raise ParameterError("NAME", None, "a study (" + ", ".join(STUDIES) + ") or --all")
    for n in names:
        if n not in STUDIES:
            raise ParameterError("NAME", n, "one of " + ", ".join(STUDIES))
    if args.preset not in PRESETS:
        raise ParameterError("--preset", args.preset, "one of " + ", ".join(PRESETS))
    if args.workers < 1:
        raise ParameterError("--workers", args.workers, ">= 1")
    overrides = parse_set(args.set)
    if args.method:
        resolve_method(args.method)
        overrides.append((None, "method", args.method))
    known = {k for n in names for k in STUDIES[n].defaults}
    for target, key, _ in overrides:
        if target is None and key not in known:
            raise ParameterError("--set", key, "a setting of " + ", ".join(names)
                                 + " (sheetfold reproduce --list)")
    return names, overrides


def _refuse_other_results(out: Path, names: list[str], preset: str,
                          overrides: list[Override]) -> None:
    """Never overwrite a result: a study's ``out/NAME.json`` made with other settings (another
    preset, other --set values) is refused before any work (exit 2), naming the folder;
    ``--force`` replaces it, another ``--out`` keeps both.  The same settings again rewrite
    it from the case cache (nothing is recomputed)."""
    for name in names:
        path = out / f"{name}.json"
        if not path.exists():
            continue
        try:
            saved = json.loads(path.read_text()).get("settings")
        except (OSError, ValueError):
            saved = None  # unreadable: not a result of ours to protect
        wanted = json.loads(json.dumps(resolve_settings(STUDIES[name], preset, overrides)))
        if saved is not None and saved != wanted:
            changed = sorted(k for k in set(saved) | set(wanted) if saved.get(k) != wanted.get(k))
            raise ParameterError("--out", str(out), f"a folder without another configuration's "
                                 f"{name}.json", f"it holds {name} with other settings "
                                 f"({', '.join(changed)}): add --force to replace it, or give "
                                 "another --out")


def _print_dry_run(args: argparse.Namespace, names: list[str], overrides: list[Override]
                   ) -> None:
    total = 0.0
    counted: set[str] = set()
    for n in names:
        d = dry_run(n, cache=args.cache, preset=args.preset, overrides=overrides, out=args.out)
        total += sum(r["estimate_seconds"] for r in d["cases"]
                     if not r["done"] and r["id"] not in counted)
        counted |= {r["id"] for r in d["cases"]}
        print(f"{n}: {d['n_cases']} cases, {d['n_done']} done, estimated "
              f"{d['estimate_seconds_left'] / 3600:.2f} h left (kernel, one core; "
              "until=steady: upper bound)")
        for r in d["cases"]:
            print(f"   {'done' if r['done'] else 'todo'} {r['id']} {r['part']} {r['method']}: "
                  f"Fr={r['froude']:g} mu/mu*={r['viscosity_ratio']:g} "
                  f"a0={r['spacing_lc']:g} l_c dt={r['dt']:.3g} s fed<={r['fed_length_lc']} "
                  f"l_c ({r['until']}) ~{r['estimate_seconds'] / 60:.1f} min")
    print(f"total: estimated {total / 3600:.2f} h of kernel time left (cases shared by "
          "studies counted once)")


def _command(args: argparse.Namespace) -> str:
    """The command line a study JSON records (defaults left out)."""
    parts = ["--all"] if args.all else list(args.names)
    if args.preset != "full":
        parts += ["--preset", args.preset]
    if args.out != DEFAULT_OUT:
        parts += ["--out", str(args.out)]
    if args.cache != DEFAULT_CACHE:
        parts += ["--cache", str(args.cache)]
    parts += [f"--set {x}" for x in args.set]
    if args.method:
        parts += ["--method", args.method]
    return "sheetfold reproduce " + " ".join(parts)


def cmd(args: argparse.Namespace) -> int:
    if args.list:
        _print_list()
        return 0
    if args.table:
        sys.stdout.write(all_tables(args.out))
        return 0
    names, overrides = _checked(args)
    if args.dry_run:  # (writes nothing: no result to protect)
        _print_dry_run(args, names, overrides)
        return 0
    if not args.force:
        _refuse_other_results(Path(args.out), names, args.preset, overrides)
    t0 = time.perf_counter()
    command = _command(args)
    # SIGTERM / SIGHUP stop it as Ctrl-C does; the case cache keeps what finished, and the
    # same command again recomputes none of it and resumes the rest from their checkpoints
    with interrupts() as received:
        try:
            for n in names:
                _run_and_report(n, args, overrides, command)
        except KeyboardInterrupt:
            print("reproduce: interrupted; the same command goes on from here (finished "
                  "cases are kept, unfinished ones resume from their checkpoints)",
                  file=sys.stderr)
            return exit_status(received)
    print(f"reproduce: {len(names)} stud{'y' if len(names) == 1 else 'ies'} in "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


def _run_and_report(name: str, args: argparse.Namespace, overrides, command: str) -> None:
    doc = run_study(name, out=args.out, cache=args.cache, preset=args.preset,
                    overrides=overrides, workers=args.workers, progress=not args.quiet,
                    command=command, figure=not args.no_figure)
    ri = doc["run_info"]
    print(f"{name}: wrote {Path(args.out) / (name + '.json')} in {ri['wall_seconds']:.1f} s "
          f"({ri['cases']} cases: {ri['cases_ran']} run, {ri['cases_skipped']} already done"
          f"{', ' + str(ri['cases_failed']) + ' failed' if ri['cases_failed'] else ''})")


def register(subparsers) -> None:
    p = subparsers.add_parser("reproduce", help="reproduce the paper's studies (REPRODUCTION.md)",
                              description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", metavar="NAME", help="studies: " + ", ".join(STUDIES))
    p.add_argument("--all", action="store_true", help="every study, in order")
    p.add_argument("--out", default=DEFAULT_OUT, help="folder for NAME.json, NAME.png "
                   "(default %(default)s)")
    p.add_argument("--cache", default=DEFAULT_CACHE, help="folder of the simulation cases "
                   "(default %(default)s)")
    p.add_argument("--preset", default="full", help="full (default) or quick (tiny settings)")
    p.add_argument("--set", action="append", default=[], metavar="[STUDY.]KEY=VALUE",
                   help="change a study setting (TOML value; repeatable)")
    p.add_argument("--method", default=None, help="time integrator for every study: auto "
                   f"(default: {STUDY_METHOD}, the integrator the committed results were run "
                   "with, or reference where the package lacks it) or a method name")
    p.add_argument("--workers", type=int, default=1, help="case processes (default 1)")
    p.add_argument("--dry-run", action="store_true",
                   help="list the cases, done or not, with estimated times; run nothing")
    p.add_argument("--list", action="store_true", help="the studies and their settings")
    p.add_argument("--table", action="store_true",
                   help="print the tables of REPRODUCTION.md from OUT/*.json (markdown): "
                   "paper vs ours, numerics and compute time, quasistatic, convergence")
    p.add_argument("--no-figure", action="store_true", help="write the JSON only")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--force", action="store_true",
                   help="replace results in --out made with other settings (refused without)")
    p.set_defaults(func=cmd)
