"""What each open modelling choice does: the dynamic case run with every option at its
default, at the paper-literal value one at a time, and all paper-literal together.

    sheetfold options-study [--fed-length-lc 40] [--out docs/options] [--jobs 2]

Writes ``OUT/options.json`` and ``OUT/options.md`` (the table in docs/model.md).  Measured
per variant (definitions in docs/model.md):

* ``max_bending_angle_deg``: the 30-degree rule;
* ``landed_drift_lc``: the largest x-displacement, between mid-run and the end, of particles
  lying on the ground at both times (creep/slip of sheet that should be at rest);
* ``airborne_landed_fraction``: of the sheet lying on the ground behind the active fold at
  mid-run, the fraction off the ground at the end (bouncing or lifted);
* ``feed_kick_v0``: the largest lateral speed of the 10 free particles below the feed, / V0;
* ``budget_residual``: energy budget residual / energy input;
* touchdowns, the fold metrics when the fold analysis is available, wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..params import OPTION_CHOICES

ROOT_EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "dynamic.toml"


def variants() -> dict[str, list[str]]:
    """The default; each option at its other value; every option paper-literal."""
    out: dict[str, list[str]] = {"default": []}
    literal: list[str] = ["numerics.contact_damping_ratio=0"]
    for name, (choices, paper, default) in OPTION_CHOICES.items():
        for other in choices:
            if other != default:
                out[f"{name}={other}"] = [f'numerics.{name}="{other}"']
        if paper != default:
            literal.append(f'numerics.{name}="{paper}"')
    out["contact_damping_ratio=0"] = ["numerics.contact_damping_ratio=0"]
    out["all paper-literal"] = literal
    return out


def measure(problem, result, frames_pos: list[np.ndarray], kicks: list[float]) -> dict[str, Any]:
    l_c = problem.derived.gravitobending_length
    tol = 0.005 * l_c
    from .. import state as st

    final = frames_pos[-1]
    mid = frames_pos[len(frames_pos) // 2]
    # "behind the active fold": more than 10 l_c of sheet (one fold and more) below the
    # highest landed particle at mid-run, so nothing but creep or bouncing can move it
    flags = result.state.flags[: result.state.n]
    landed = np.flatnonzero((flags & st.LANDED) > 0)
    back = int(10 * l_c / problem.numerics.spacing)
    k = len(mid)
    mid_top = int(np.flatnonzero(mid[:, 1] < tol).max()) if (mid[:, 1] < tol).any() else 0
    behind = np.arange(k) < mid_top - back
    on_both = behind & (mid[:, 1] < tol) & (final[:k, 1] < tol)
    drift = float(np.abs(final[:k, 0] - mid[:, 0])[on_both].max() / l_c) if on_both.any() else float("nan")
    # of the sheet lying on the ground behind the fold at mid-run, how much is off it at the end
    lying = np.flatnonzero(behind & (mid[:, 1] < tol))
    airborne = float((final[lying, 1] > tol).mean()) if len(lying) else float("nan")
    e = result.summary["energy"]
    row = {
        "max_bending_angle_deg": result.summary["stats"]["max_bending_angle_deg"],
        "landed_drift_lc": drift,
        "airborne_landed_fraction": airborne,
        "feed_kick_v0": max(kicks) / problem.feed.speed if kicks else float("nan"),
        "budget_residual": e["residual"] / max(abs(e["input_total"]), 1e-300),
        "touchdowns": result.summary["folds"]["touchdowns"],
        "wall_seconds": result.summary["stats"]["wall_seconds"],
    }
    steady = result.summary.get("steady")
    if steady:
        for key in ("fold_length_lc", "fold_width_lc", "fold_height_lc", "morphology", "n_folds",
                    "reached"):
            row[key] = steady.get(key)
    return row


def run_variant(args: tuple[str, list[str], float, list[str]]) -> tuple[str, dict[str, Any]]:
    from .. import config
    from ..cli import _analyser
    from ..simulation import UnstableRunError, simulate

    name, overrides, fed, base = args
    problem = config.load(ROOT_EXAMPLE, [*base, *overrides, f"run.fed_length_lc={fed}",
                                         "run.frames=200"])
    frames: list[np.ndarray] = []
    kicks: list[float] = []

    def on_frame(s):
        n = s.n
        frames.append(s.pos[:n].copy())
        kicks.append(float(np.abs(s.vel[max(n - 12, 0): n - 2, 0]).max()))

    try:
        result = simulate(problem, on_frame=on_frame, analyse=_analyser())
    except UnstableRunError as err:
        return name, {"status": "unstable", "message": str(err)}
    row = {"overrides": overrides, "status": result.status, **measure(problem, result, frames, kicks)}
    return name, row


COLUMNS = [("max_bending_angle_deg", "max angle [deg]", "{:.1f}"),
           ("landed_drift_lc", "landed drift [l_c]", "{:.2e}"),
           ("airborne_landed_fraction", "landed but airborne", "{:.3f}"),
           ("feed_kick_v0", "feed kick [V0]", "{:.2f}"),
           ("budget_residual", "budget residual", "{:.1e}"),
           ("touchdowns", "touchdowns", "{}"),
           ("fold_length_lc", "l_f [l_c]", "{:.2f}"),
           ("fold_width_lc", "w_f [l_c]", "{:.2f}"),
           ("fold_height_lc", "h_f [l_c]", "{:.2f}"),
           ("morphology", "morphology", "{}"),
           ("reached", "steady", "{}")]


def table(rows: dict[str, dict[str, Any]]) -> str:
    cols = [c for c in COLUMNS if any(c[0] in r for r in rows.values())]
    lines = ["| variant | " + " | ".join(c[1] for c in cols) + " |",
             "|---|" + "---|" * len(cols)]
    for name, r in rows.items():
        cells = []
        for key, _, fmt in cols:
            v = r.get(key)
            cells.append("-" if v is None else (fmt.format(v) if not isinstance(v, (str, bool))
                                                else str(v).lower()))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def cmd(args: argparse.Namespace) -> int:
    from ..io import write_json_atomic

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = list(args.set or [])
    jobs = [(name, ov, args.fed_length_lc, base) for name, ov in variants().items()
            if not any(o.split("=")[0] == b.split("=")[0] for o in ov for b in base)]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = dict(pool.map(run_variant, jobs))
    write_json_atomic(out / f"{args.name}.json", {"fed_length_lc": args.fed_length_lc,
                                                 "case": str(ROOT_EXAMPLE.name), "base": base,
                                                 "rows": rows})
    command = " ".join(["sheetfold options-study", f"--fed-length-lc {args.fed_length_lc:g}",
                        *[f"--set {b}" for b in base], f"--name {args.name}"])
    text = (f"Dynamic case ({ROOT_EXAMPLE.name}), {args.fed_length_lc:g} l_c fed"
            + (f", base: {', '.join(base)}" if base else "") + f". Made by `{command}`.\n\n"
            + table(rows))
    tmp = out / f"{args.name}.md.tmp"
    tmp.write_text(text)
    tmp.replace(out / f"{args.name}.md")
    print(text)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("options-study",
                              help="measure the effect of each modelling option (docs/model.md)")
    p.add_argument("--fed-length-lc", type=float, default=40.0)
    p.add_argument("--out", default="docs/options")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="applied to every variant (a variant of the same key is dropped)")
    p.add_argument("--name", default="options", help="output file stem (OUT/NAME.json, .md)")
    p.set_defaults(func=cmd)


if __name__ == "__main__":
    sys.exit(cmd(argparse.Namespace(out="docs/options", fed_length_lc=40.0, jobs=2, set=[],
                                    name="options")))
