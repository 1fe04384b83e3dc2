"""The fast method's speed in two checkouts, side by side in one run (no compile timings).

    python bench/speed_pair.py --baseline DIR [--candidate .] [--repeat 3]
                               [--fast-fed-length-lc 100] [--json bench/results/speed_pair.json]
                               [--method implicit-verlet]

The ``fast`` timing job of ``bench/compare_checkouts.py`` alone (examples/steady.toml,
``fast``, sleeping on, ``run.until = "length"``, 1200 frames, after a warm-up in the same
process; each run a fresh process of its checkout, numba's cache in a temporary folder per
checkout, so only each checkout's first run compiles), the checkouts alternating
(baseline, candidate; then candidate, baseline). Reports the median wall and CPU seconds
per simulated second of each and their ratio candidate / baseline, and each run's results
(sha256 of the final state, energy, folds: the candidate's differ where its physics does).
``--method`` times the same run with another ``numerics.method`` (e.g. implicit-verlet,
the studies' method).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import compare_checkouts as cc  # noqa: E402
from kernel import machine  # noqa: E402

FIELDS = ("wall_seconds_per_simulated_second", "wall_seconds_per_simulated_second_cpu")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", type=Path, required=True)
    ap.add_argument("--candidate", type=Path, default=Path("."))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fast-fed-length-lc", type=float, default=100.0)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--method", default=None,
                    help="time the same run with this numerics.method instead of fast")
    args = ap.parse_args(argv)
    checkouts = {"baseline": args.baseline.resolve(), "candidate": args.candidate.resolve()}
    args.ref_fed_length_lc, args.tiny_lc = 0.5, 0.1  # unused: plan() wants them
    job = next(j for j in cc.plan(False, args) if j["name"] == "fast")
    if args.method:
        job = {**job, "case": f"fast:{args.method}"}
    runs = {who: [] for who in checkouts}
    started = time.strftime("%Y-%m-%d %H:%M:%S")
    with tempfile.TemporaryDirectory(prefix="sheetfold-speed-") as tmpname:
        tmp = Path(tmpname)
        for i in range(args.repeat):
            order = ["baseline", "candidate"][:: -1 if i % 2 else 1]
            for who in order:
                res = cc.run_child(checkouts[who], job, tmp / f"numba-{who}", tmp)
                runs[who].append(res)
                print(f"repeat {i + 1}/{args.repeat} {who:>9}: "
                      f"{res['wall_seconds_per_simulated_second']:.4g} wall s / sim s, "
                      f"{res['wall_seconds_per_simulated_second_cpu']:.4g} CPU s / sim s",
                      file=sys.stderr, flush=True)
    summary = {}
    for field in FIELDS:
        med = {who: cc.median([r[field] for r in rs]) for who, rs in runs.items()}
        summary[field] = {**med, "ratio": med["candidate"] / med["baseline"]}
    out = {"benchmark": "speed_pair", "machine": machine(), "started": started,
           "checkouts": {k: cc.git_info(p) for k, p in checkouts.items()},
           "job": job, "summary": summary,
           "runs": {who: [{k: r.get(k) for k in (*FIELDS, *cc.RESULT_KEYS)}
                          for r in rs] for who, rs in runs.items()}}
    print(json.dumps(summary, indent=1))
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
