"""What the kill-safe outputs cost a run (docs/outputs.md, "What it costs").

    python bench/io_cost.py [--config examples/dynamic.toml] [--set run.fed_length_lc=3]
                            [--repeat 3] [--json bench/results/io_cost.json]

Two measures of the same runs:

* *instrumented*: the wall time spent inside the trajectory writer (collecting frames,
  committing chunks and ``trajectory.h5``, merging, the final file) and writing
  checkpoints, as a share of the run's wall time.  Robust on a loaded machine: it times
  only the output code.
* *end to end*: the wall time of the run writing to a folder against the same run with
  no outputs (``simulate(problem)``), interleaved, best of ``--repeat``.  The difference
  also holds the energy ledger and stability check of each frame, done either way, so it
  is an upper bound, and noisy where other work shares the machine.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


_depth = [0]


def _timed(owner, name: str, spent: dict[str, float]) -> None:
    """Wrap ``owner.name`` so that its wall time adds up in ``spent[name]``; a call made
    inside another timed one (``append`` -> ``flush``) is counted in the outer one only."""
    real = getattr(owner, name)

    def wrapper(*args, **kw):
        if _depth[0]:
            return real(*args, **kw)
        _depth[0] += 1
        t0 = time.perf_counter()
        try:
            return real(*args, **kw)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
            _depth[0] -= 1

    setattr(owner, name, wrapper)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "examples" / "dynamic.toml"))
    ap.add_argument("--set", action="append", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    sets = args.set if args.set is not None else ["run.fed_length_lc=3"]

    import sheetfold as sf
    from sheetfold import config, io

    problem = config.load(args.config, sets)
    sf.simulate(config.load(args.config, [*sets, "run.fed_length_lc=0.05"]))  # compile
    spent: dict[str, float] = {}
    for name in ("__init__", "append", "commit_due", "flush", "close", "truncate"):
        if hasattr(io.TrajectoryWriter, name):  # (also runs on the writer before this one)
            _timed(io.TrajectoryWriter, name, spent)
    _timed(io, "write_checkpoint", spent)

    rows = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sf.simulate(problem)
        bare = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            before = dict(spent)
            t0 = time.perf_counter()
            sf.simulate(problem, Path(tmp) / "run")
            wall = time.perf_counter() - t0
            own = {k: spent.get(k, 0.0) - before.get(k, 0.0) for k in spent}
            io_s = sum(own.values())
            frames = len(io.Trajectory(Path(tmp) / "run"))
        rows.append({"wall_with_outputs": wall, "wall_without_outputs": bare,
                     "output_seconds": io_s, "frames": frames,
                     "breakdown": {k: round(v, 4) for k, v in own.items()}})
        print(f"run {wall:.2f} s (no outputs {bare:.2f} s): outputs {io_s:.3f} s = "
              f"{100 * io_s / wall:.2f} % of the run; end to end "
              f"{100 * (wall - bare) / bare:+.2f} %; {frames} frames", flush=True)
    best = min(rows, key=lambda r: r["output_seconds"] / r["wall_with_outputs"])
    print(f"instrumented share (best of {args.repeat}): "
          f"{100 * best['output_seconds'] / best['wall_with_outputs']:.2f} %")
    if args.json:
        Path(args.json).write_text(json.dumps({"config": args.config, "set": sets,
                                               "commit_seconds": io.COMMIT_SECONDS,
                                               "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
