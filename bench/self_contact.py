"""Self-contact on a folding run: what it costs and what it keeps (issue #11 section 3).

    python bench/self_contact.py [--method fast] [--fed-length-lc 100] [--repeats 3]
                                 [--set KEY=VALUE ...] [--json FILE]

The paper's dynamic case (examples/steady.toml: H = 9 l_c, Fr = 0.5, mu/mu_* = 2) run
for the fed length with ``[sheet] self_contact`` off and on, in one process after a
warm-up of both (no compile time in the timings), sleeping off in both (the
contact's own cost, with no sheet frozen in either), ``--repeats`` times each, off and on alternating (a drift of the shared
machine's load hits both alike).  Reports per run the wall seconds (``time.perf_counter``)
and CPU seconds (``time.process_time``: what a shared machine's load disturbs less), their
medians over the repeats and the ratios of the medians on / off, the smallest gap between
non-adjacent segments over the run in units of h, the crossings, the energy budget's
residual over the energy put in, the touchdowns and the fold metrics; and the run's dt
against the bending kicks' and the contact kick's stability limits.  ``--set`` adds
overrides to both runs (e.g. ``sheet.self_friction=0.4``).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

from kernel import emit  # bench/kernel.py: the benchmarks' JSON output
from sheetfold import config, simulate, timestep
from sheetfold.analysis import runs

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "steady.toml"


def problem(method: str, fed_length_lc: float, on: bool, extra: tuple[str, ...] = ()):
    return config.load(EXAMPLE, [f"sheet.self_contact={'true' if on else 'false'}",
                                 f"numerics.method={method}", "numerics.sleeping=false",
                                 "run.until=length", f"run.fed_length_lc={fed_length_lc}",
                                 "run.frames=400", *extra])


def one(method: str, fed_length_lc: float, on: bool, extra: tuple[str, ...] = ()) -> dict:
    p = problem(method, fed_length_lc, on, extra)
    start, wall = time.process_time(), time.perf_counter()
    res = simulate(p, analyse=runs.summarise_run)
    cpu, wall = time.process_time() - start, time.perf_counter() - wall
    s, e = res.summary, res.summary["energy"]
    stats = s["stats"]
    gap = stats.get("min_self_gap")
    h = p.sheet.thickness
    return {
        "self_contact": on, "cpu_seconds": cpu, "wall_seconds": wall, "status": s["status"],
        "simulated_seconds": stats["simulated_seconds"], "n_particles": stats["n_particles"],
        "min_self_gap_h": None if gap is None else gap / h,
        "self_crossings": stats.get("self_crossings"),
        "residual_over_input": e["residual"] / max(e["input_total"], 1e-300),
        "dissipated_self_contact_damping": e.get("dissipated_self_contact_damping"),
        "dissipated_self_friction": e.get("dissipated_self_friction"),
        "input_total": e["input_total"],
        "touchdowns": s["folds"]["touchdowns"],
        "n_folds": s["folds"].get("n_folds"),
        "steady": {k: v for k, v in (s.get("steady") or {}).items() if not isinstance(v, list)},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--method", default="fast")
    ap.add_argument("--fed-length-lc", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for both runs (repeatable)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    extra = tuple(args.set)
    if args.repeats < 1:
        ap.error(f"--repeats {args.repeats}: must be >= 1")
    for on in (False, True):  # warm-up: compile (or load) both kernels
        one(args.method, 0.05, on, extra)
    repeats = [[one(args.method, args.fed_length_lc, on, extra) for on in (False, True)]
               for _ in range(args.repeats)]
    out = {"command": f"python bench/self_contact.py --method {args.method} "
                      f"--fed-length-lc {args.fed_length_lc:g} --repeats {args.repeats}"
                      + "".join(f" --set {x}" for x in extra),
           "method": args.method, "fed_length_lc": args.fed_length_lc,
           "repeats": args.repeats, "machine": machine(),
           "time_step": time_step(problem(args.method, args.fed_length_lc, True, extra))}
    for clock in ("wall", "cpu"):
        off, on = ([r[i][f"{clock}_seconds"] for r in repeats] for i in (0, 1))
        out[f"{clock}_seconds_off"], out[f"{clock}_seconds_on"] = off, on
        out[f"{clock}_ratio_on_over_off"] = statistics.median(on) / statistics.median(off)
    out["runs"] = repeats[-1]  # the physics is the same in every repeat (deterministic)
    emit(out, args.json, default=float)
    return 0


def time_step(p) -> dict:
    """The run's dt against the limits it is chosen from (docs/ground.md "Self-contact"):
    the bending kicks' dt_b and self-contact's kick limit (``derived.dt_self_contact``)."""
    d = p.derived
    bending = timestep.BendingBound.bending_limit(d)
    return {"dt": p.dt, "bending_limit": bending, "dt_self_contact": d.dt_self_contact,
            "dt_over_dt_self_contact": p.dt / d.dt_self_contact,
            "dt_self_contact_over_bending_limit": d.dt_self_contact / bending,
            "largest_accepted": {name: rule.limit(d)[0] for name, rule in timestep.RULES.items()}}


def machine() -> dict:
    """What the timings ran on."""
    info = Path("/proc/cpuinfo")
    names = [line.split(":", 1)[1].strip() for line in
             (info.read_text().splitlines() if info.exists() else []) if line.startswith("model name")]
    return {"processor": names[0] if names else platform.machine(),
            "cpus": os.cpu_count(), "load_average": os.getloadavg(),
            "python": platform.python_version()}


if __name__ == "__main__":
    raise SystemExit(main())
