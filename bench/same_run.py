"""Are two run folders the same run, bit for bit?  (A change that must not touch a run:
e.g. the main job with self-contact off, before and after a self-contact change.)

    python bench/same_run.py RUN_A RUN_B

Compares every frame's time, positions and velocities (``trajectory.h5``) exactly, and
summary.json less what depends on the wall clock (the timings; what is summed or sampled
per kernel call, whose length is set by wall time: the particle-steps count, self-contact's
smallest gap and crossings) and the version string.
Prints the verdict and any summary entries that differ; exit status 0 if the runs are the
same, 1 if not.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from sheetfold.io import Trajectory

#: summary["stats"] entries that depend on the wall clock: timings, and what is summed or
#: sampled per kernel call (a call lasts ~0.2 s of wall time): the particle steps and the
#: self-contact gaps and crossings
CLOCKED = ("wall_seconds", "ns_per_particle_step", "wall_seconds_per_simulated_second",
           "particle_steps", "min_self_gap", "self_crossings")


def _summary(run: Path) -> dict[str, Any]:
    s = json.loads((run / "summary.json").read_text())
    s.pop("sheetfold_version", None)
    for k in CLOCKED:
        s["stats"].pop(k, None)
    return s


def differences(a: Path, b: Path) -> list[str]:
    """What differs between runs ``a`` and ``b`` (empty: the same run)."""
    ta, tb = Trajectory(a), Trajectory(b)
    if len(ta) != len(tb):
        return [f"frames: {len(ta)} against {len(tb)}"]
    out = []
    if not np.array_equal(np.asarray(ta.time), np.asarray(tb.time)):
        out.append("frame times")
    for k in range(len(ta)):
        if not (np.array_equal(ta.positions(k), tb.positions(k))
                and np.array_equal(ta.velocities(k), tb.velocities(k))):
            out.append(f"frame {k} and later")
            break
    sa, sb = _summary(a), _summary(b)
    for key in sorted(set(sa) | set(sb)):
        if sa.get(key) != sb.get(key):
            out.append(f"summary {key}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    args = ap.parse_args(argv)
    diff = differences(args.a, args.b)
    frames = len(Trajectory(args.a))
    print(f"the same run ({frames} frames)" if not diff else "differ: " + ", ".join(diff))
    return 1 if diff else 0


if __name__ == "__main__":
    raise SystemExit(main())
