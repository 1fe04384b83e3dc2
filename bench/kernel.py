"""Reference-kernel benchmark: ns per particle-step on a fed-sheet run, and wall seconds per
simulated second for the paper's dynamic case.

    python bench/kernel.py [--fed-length-lc 6] [--repeat 3] [--json bench/results/kernel.json]

Runs the dynamic case (H = 9 l_c, V0 = 0.5 sqrt(gH), mu/mu_* = 2) with the default
numerics on one core (numba runs single-threaded), after a warm-up that compiles the kernel;
``--repeat N`` runs it N times and reports the fastest (the least disturbed by other load),
with every run's numbers kept in the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def emit(out: dict, path: Path | None, **dumps) -> None:
    """Print a benchmark's JSON, and write it to ``path`` (its ``--json``) if given."""
    text = json.dumps(out, indent=1, **dumps)
    print(text)
    if path:
        path.write_text(text + "\n")


def machine() -> dict:
    import numba
    import numpy

    info = {"python": sys.version.split()[0], "numpy": numpy.__version__,
            "numba": numba.__version__, "platform": platform.platform(),
            "processor": platform.processor(), "cpu_count": os.cpu_count()}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        info["load_average"] = os.getloadavg()
    except OSError:
        pass
    return info


def run_case(fed_length_lc: float, spacing_lc: float) -> dict:
    from sheetfold import config, simulate

    problem = config.load(ROOT / "examples" / "dynamic.toml",
                          [f"run.fed_length_lc={fed_length_lc}", f"numerics.spacing_lc={spacing_lc}",
                           "run.frames=20"])
    t0 = time.perf_counter()
    result = simulate(problem)
    total = time.perf_counter() - t0
    st = result.summary["stats"]
    return {"fed_length_lc": fed_length_lc, "spacing_lc": spacing_lc,
            "ns_per_particle_step": st["ns_per_particle_step"],
            "wall_seconds_per_simulated_second": st["wall_seconds_per_simulated_second"],
            "simulated_seconds": st["simulated_seconds"], "kernel_wall_seconds": st["wall_seconds"],
            "total_wall_seconds": total, "steps": st["steps"], "dt": st["dt"],
            "particles_final": st["n_particles"], "particle_steps": st["particle_steps"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fed-length-lc", type=float, default=6.0)
    ap.add_argument("--spacing-lc", type=float, default=0.1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    run_case(0.05, args.spacing_lc)  # warm-up: compile / load the numba cache
    runs = [run_case(args.fed_length_lc, args.spacing_lc) for _ in range(max(1, args.repeat))]
    row = min(runs, key=lambda r: r["ns_per_particle_step"])
    out = {"benchmark": "reference kernel, dynamic case", "machine": machine(), "result": row,
           "all_runs": runs}
    print(json.dumps(out, indent=2))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
