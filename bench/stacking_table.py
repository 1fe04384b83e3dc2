"""Stacked against unstacked folds, side by side (docs/ground.md, "Stacked and unstacked
folds side by side"; issue #11 section 3).

    python bench/stacking_table.py --out runs/stacking --json bench/results/stacking_table.json
    python bench/stacking_table.py NAME=RUN_DIR ...   # tabulate runs made otherwise

Runs the main job (examples/steady.toml: the paper's dynamic case, H = 9 l_c, Fr = 0.5,
mu/mu_* = 2, fast method, sleeping, until its folds are steady or 150 l_c are fed) through
``sheetfold run``, once per case of :data:`CASES` (without self-contact: the paper's folds
pass through the laid sheet; with it: they stack), each in its own process, and prints one
markdown row per run from its summary.json: the steady (or, not reached, the
after-start-up) l_f, w_f, h_f (from the surface the fold landed on), the morphology, the
pile height under the folds and of the final pile, the touchdowns (the analysis's, of them
on the pile, and the kernel's ground contacts), the smallest gap between non-adjacent
segments and the crossings, the particles asleep at the end (and, in the JSON, the
fastest particle on the frames over V0: what sleeping's reach assumes), the energy budget's residual
over the energy put in, and the CPU seconds of the run's process (the machine is shared:
CPU, not wall).  A run folder already holding a finished run of the same case is reused.
``--json`` writes the same numbers and each run's fold table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from sheetfold.analysis import pile, regime
from sheetfold.io import Trajectory

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "steady.toml"

#: name -> the ``--set`` overrides of examples/steady.toml
CASES = {
    "unstacked (paper; the main job)": [],
    "stacked, frictionless layers": ["sheet.self_contact=true"],
    # the ground's coefficient (ground.friction_static = 1)
    "stacked, friction 1 between layers": ["sheet.self_contact=true", "sheet.self_friction=1.0"],
}

FOLD_KEYS = ("index", "side_name", "first_particle", "last_particle", "touchdown_time",
             "fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc",
             "morphology", "complete", "closed_on", "pile_height_lc", "fold_top_lc")


def make(name: str, out: Path) -> float | None:
    """Run case ``name`` into ``out`` in its own process unless ``out`` holds it finished;
    the process's CPU seconds (kept in ``out/cpu_seconds.json``; None if not known)."""
    done, cpu = out / "summary.json", out / "cpu_seconds.json"
    if done.exists() and json.loads(done.read_text())["status"] == "completed":
        return json.loads(cpu.read_text()) if cpu.exists() else None
    cmd = [sys.executable, "-m", "sheetfold.cli", "run", str(EXAMPLE), "--out", str(out),
           "--force", "--quiet"]
    for setting in CASES[name]:
        cmd += ["--set", setting]
    child = subprocess.Popen(cmd)
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode:
        raise subprocess.CalledProcessError(child.returncode, cmd)
    seconds = usage.ru_utime + usage.ru_stime
    cpu.write_text(json.dumps(seconds))
    return seconds


def row(name: str, run: Path, cpu: float | None = None) -> dict[str, Any]:
    s = json.loads((run / "summary.json").read_text())
    folds, st, e = s["folds"], s["steady"], s["energy"]
    laid_pile = folds.get("pile")
    used = [f for f in folds["list"] if f["index"] >= 1 and f["complete"]]
    if st["steady_from_fold"] is not None:
        used = [f for f in used if f["index"] >= st["steady_from_fold"]]
    piles = [f["pile_height_lc"] for f in used if "pile_height_lc" in f]
    gap = s["stats"].get("min_self_gap")
    traj = Trajectory(run)  # the fastest particle on the frames (sleeping's speed bound)
    fastest = max(float(np.hypot(*traj.velocities(k).T).max()) for k in range(len(traj)))
    h = s["parameters"]["sheet"]["thickness"]
    # how the final sheet stacks (D: the contact distance; h without self-contact)
    layers = pile.layer_spacings(traj.positions(len(traj) - 1), s["parameters"]["numerics"][
        "spacing"], (folds.get("pile") or {}).get("contact_distance", h))
    return {
        "name": name, "run": str(run),
        "self_contact": bool(s["parameters"]["sheet"].get("self_contact", False)),
        "self_friction": s["parameters"]["sheet"].get("self_friction", 0.0),
        "fed_length_lc": s["stats"]["fed_length"] / s["derived"]["gravitobending_length"],
        "steady_reached": st["reached"], "steady_from_fold": st["steady_from_fold"],
        "n_folds": st["n_folds"],
        **{k: st[k] for k in ("fold_length_lc", "fold_length_std_lc", "fold_width_lc",
                              "fold_width_std_lc", "fold_height_lc", "fold_height_std_lc",
                              "morphology", "morphology_counts", "alternating")},
        "pile_height_under_folds_lc": (sum(piles) / len(piles)) if piles else None,
        "final_pile_max_lc": laid_pile["final_max_height_lc"] if laid_pile else None,
        "final_pile_mean_lc": laid_pile["final_mean_height_lc"] if laid_pile else None,
        "final_layers": layers["max_layers"], "final_contact_gaps": layers["contact_gaps"],
        **{f"final_{k}_h": None if layers[k] is None else layers[k] / h
           for k in ("q1_gap", "median_gap", "q3_gap")},
        "touchdowns": (len(laid_pile["touchdown_particles"]) if laid_pile
                       else folds["touchdowns"]),
        "touchdowns_pile": laid_pile["touchdowns_pile"] if laid_pile else None,
        "kernel_ground_touchdowns": folds["touchdowns"],
        "min_self_gap_h": None if gap is None else gap / s["parameters"]["sheet"]["thickness"],
        "self_crossings": s["stats"].get("self_crossings"),
        "sleeping": bool(s["parameters"]["numerics"].get("sleeping", False)),
        "particles_asleep": s["stats"]["particles_asleep"],
        "fastest_over_feed_speed": fastest / s["parameters"]["feed"]["speed"],
        "n_particles": s["stats"]["n_particles"],
        "residual_over_input": e["residual"] / e["input_total"],
        "wall_seconds": s["stats"]["wall_seconds"], "cpu_seconds": cpu,
        # judged on the touchdowns on the pile too (analysis/regime.py; a summary.json
        # written before it learnt them judged on the ground's alone)
        "regime": regime.of_run(folds["list"], s)["regime"],
        "folds": [{k: f.get(k) for k in FOLD_KEYS} for f in folds["list"]],
    }


def _f(v: Any, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def markdown(rows: list[dict[str, Any]]) -> str:
    head = ("| run | folds used | l_f / l_c | w_f / l_c | h_f / l_c (from the surface) | "
            "morphology | regime | pile under the folds / l_c | final pile max, mean / l_c | "
            "final sheet: most layers, gaps in contact / h (median, quartiles) | "
            "touchdowns (on pile; kernel's ground) | fed / l_c | smallest gap / h, crossings | "
            "asleep at the end | residual / input | CPU s |")
    lines = [head, "|" + "---|" * 16]
    for r in rows:
        used = (f"{r['n_folds']} (steady from {r['steady_from_fold']})" if r["steady_reached"]
                else f"{r['n_folds']} (not steady)")
        lines.append(
            f"| {r['name']} | {used} | {_f(r['fold_length_lc'])} +- {_f(r['fold_length_std_lc'])}"
            f" | {_f(r['fold_width_lc'])} +- {_f(r['fold_width_std_lc'])}"
            f" | {_f(r['fold_height_lc'])} +- {_f(r['fold_height_std_lc'])} | {r['morphology']}"
            f" | {r['regime']} | {_f(r['pile_height_under_folds_lc'], '.3f')}"
            f" | {_f(r['final_pile_max_lc'])}, {_f(r['final_pile_mean_lc'], '.3f')}"
            f" | {r['final_layers']}, {_f(r['final_median_gap_h'], '.3f')}"
            f" ({_f(r['final_q1_gap_h'], '.3f')}-{_f(r['final_q3_gap_h'], '.3f')})"
            f" | {r['touchdowns']} ({_f(r['touchdowns_pile'], 'd')}; {r['kernel_ground_touchdowns']})"
            f" | {r['fed_length_lc']:.0f}"
            f" | {_f(r['min_self_gap_h'])}, {_f(r['self_crossings'], 'd')}"
            f" | {r['particles_asleep'] if r['sleeping'] else 'off'} of {r['n_particles']}"
            f" | {r['residual_over_input']:.1e} | {_f(r['cpu_seconds'], '.0f')} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="*", help="NAME=RUN_DIR: tabulate these instead")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "stacking",
                    help="folder of the cases' run folders")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--jobs", type=int, default=1, help="cases run at once")
    args = ap.parse_args(argv)
    if args.runs:
        rows = [row(name, Path(d)) for name, d in (r.split("=", 1) for r in args.runs)]
    else:
        outs = [args.out / f"case{i}" for i in range(len(CASES))]
        with ThreadPoolExecutor(max(1, args.jobs)) as pool:
            cpu = list(pool.map(make, CASES, outs))
        rows = [row(name, out, c) for name, out, c in zip(CASES, outs, cpu)]
    print(markdown(rows))
    if args.json:
        doc = {"command": "python bench/stacking_table.py" + (
                   "" if args.runs else f" --out {args.out}") + f" --json {args.json}",
               "cases": {name: CASES.get(name) for name in (r["name"] for r in rows)},
               "runs": rows}
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
