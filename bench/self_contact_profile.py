"""Where self-contact's cost goes on a folding run (issue #11 section 3).

    python bench/self_contact_profile.py [--fed-length-lc 40] [--json FILE]

Runs bench/self_contact.py's problem (the paper's dynamic case, fast method, sleeping off)
with self-contact off and on once each after a warm-up, counts the neighbour list's builds
over the run (``PairList.ints[3]`` of every kernel call's list), and times on the final
state the pieces a step adds: a build of the list, the listed pairs' forces (two per fast
step: the half kicks round the stage), the keep-or-rebuild check, and for comparison the
list-free evaluation that rebuilds a hash of the pairs within D (``self_contact.forces``:
what every kick did before the list).  Wall seconds (``time.perf_counter``), best of
``--reps`` for the pieces.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from kernel import emit  # bench/kernel.py: the benchmarks' JSON output
import self_contact as bench  # bench/self_contact.py: the problem and the machine info
from sheetfold import feeding, simulate
from sheetfold.forces import pair_list
from sheetfold.forces import self_contact as sc
from sheetfold.model import Model


def best(f, reps: int) -> float:
    """The fastest of ``reps`` calls of f (the least disturbed by the shared machine)."""
    f()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fed-length-lc", type=float, default=40.0)
    ap.add_argument("--reps", type=int, default=200)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    lists = []
    allocate = Model.pair_list

    def keep(self, capacity):  # every kernel call's list, to count its builds
        pairs = allocate(self, capacity)
        if pairs is not None:
            lists.append(pairs)
        return pairs

    Model.pair_list = keep
    for on in (False, True):
        bench.one("fast", 0.05, on)
    lists.clear()
    runs = {}
    for on in (False, True):
        problem = bench.problem("fast", args.fed_length_lc, on)
        start = time.perf_counter()
        result = simulate(problem)
        runs[on] = (time.perf_counter() - start, result)
    Model.pair_list = allocate
    stats = {on: r.summary["stats"] for on, (_, r) in runs.items()}
    steps = stats[True]["steps"]
    s = runs[True][1].state
    n, pos, vel = s.n, s.pos, s.vel
    k = feeding.initial_state(bench.problem("fast", args.fed_length_lc, True))[2].constants(sc)
    pairs = sc.update_list(k, pair_list.allocate(len(pos)), pos, n)
    fx, fy = np.zeros(len(pos)), np.zeros(len(pos))
    per_step = {on: stats[on]["wall_seconds"] / stats[on]["steps"] for on in runs}
    out = {
        "command": f"python bench/self_contact_profile.py --fed-length-lc {args.fed_length_lc:g}",
        "machine": bench.machine(),
        "wall_seconds_off": runs[False][0], "wall_seconds_on": runs[True][0],
        "wall_ratio_on_over_off": runs[True][0] / runs[False][0],
        "steps": steps, "kernel_calls": len(lists),
        "list_builds": int(sum(p.ints[3] for p in lists)),
        "list_builds_per_step": float(sum(p.ints[3] for p in lists)) / steps,
        "microseconds_per_step_off": 1e6 * per_step[False],
        "microseconds_per_step_on": 1e6 * per_step[True],
        "final_state": {"n_particles": n, "listed_pairs": int(pairs.ints[2]),
                        "skin_m": float(pairs.reals[0]), "contact_distance_m": k.d},
        "microseconds": {
            "build": 1e6 * best(lambda: sc.update_list(k, pair_list.allocate(len(pos)), pos, n),
                                args.reps),
            "listed_forces": 1e6 * best(lambda: sc.listed_forces(k, pairs, pos, vel, 0, n, fx, fy),
                                        args.reps),
            "keep_check": 1e6 * best(lambda: sc.update_list(k, pairs, pos, n), args.reps),
            "list_free_forces": 1e6 * best(lambda: sc.forces(k, pos, vel, 0, n, fx, fy),
                                           args.reps),
        },
    }
    emit(out, args.json, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
