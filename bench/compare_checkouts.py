"""Side-by-side speed and results of two checkouts (issue #10, "Must not change").

    python bench/compare_checkouts.py --baseline /work/wt/baseline --candidate . \
        [--repeat 5] [--json bench/results/compare_checkouts.json] [--quick] [--check]

Every measurement runs in its own fresh subprocess of this interpreter (``sys.executable``)
with ``PYTHONPATH=<checkout>/src``, so each checkout imports its own ``sheetfold``; the child
checks that every loaded ``sheetfold`` module lies under that checkout's ``src`` (an
installed editable sheetfold cannot shadow it) and refuses to run otherwise. The children
use only the public API (``sheetfold.config.load``, ``sheetfold.simulate``,
``Result.summary``, ``Result.positions``, ``Result.velocities``, and the fold analysis hook
that ``sheetfold run`` passes to ``simulate``), each checkout's own ``examples/``, and run
one at a time, interleaved: baseline, candidate, then candidate, baseline in the next repeat
(``--order alternate``, the default, cancels a linear drift of the machine; ``--order
fixed`` keeps baseline first). The children write nothing into the checkouts: numba's cache
goes to temporary folders (``NUMBA_CACHE_DIR``), bytecode is not written.

Metrics, each the median over ``--repeat`` runs, with the ratio candidate / baseline:

* ``reference_ns_per_particle_step``: examples/dynamic.toml, ``numerics.method =
  "reference"``, ``run.fed_length_lc`` = ``--ref-fed-length-lc`` (3), 20 frames, after a
  warm-up run (0.05 l_c) in the same process; ``summary["stats"]["ns_per_particle_step"]``
  (kernel time only, as bench/kernel.py). Limit 5 %.
* ``fast_wall_s_per_sim_s``: examples/steady.toml (``fast``, sleeping on) with
  ``run.until = "length"``, ``run.fed_length_lc`` = ``--fast-fed-length-lc`` (100),
  ``run.frames = 1200`` (docs/performance.md, Targets), after a warm-up run;
  ``summary["stats"]["wall_seconds_per_simulated_second"]``. Limit 5 %.
* ``cold_compile_<method>_s`` (reference, fast): a fresh process with ``NUMBA_CACHE_DIR``
  a new empty folder; the wall time of the first ``simulate`` of a tiny problem
  (``--tiny-lc``, 0.1 l_c fed) minus that of the same call repeated in the process. One
  process per method, so neither inherits the other's compiled functions. Limit 20 %.
* ``warm_start_<method>_s``: a second fresh process reusing that cache folder, the same
  difference (loading the cached machine code, and compiling whatever numba cannot cache).
  Reported, no limit.
* the same four limited metrics in CPU time (``time.process_time`` of the child): the
  compile's CPU seconds, and the kernel metrics scaled by the ``simulate`` call's CPU / wall
  fraction (an estimate). Less sensitive to other processes on a shared machine; no verdict.

Results: the reference and fast runs above (and the tiny runs) record sha256 of the final
positions and velocities, the energy ledger (``summary["energy"]``), the touchdown count and
the fold analysis (``summary["steady"]``, ``n_folds``); per case the JSON says whether the
two checkouts are bit-identical and whether each checkout repeated itself exactly.

Writes the JSON (machine, both commits, every run, medians, ratios) and prints markdown
tables. ``--quick`` is a smoke test (1 repeat, 0.5 l_c reference, 10 l_c fast).
``--check`` exits 1 when a limit is missed or results differ (no test asserts timings).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: metric -> (label, limit on candidate / baseline or None)
METRICS = {
    "reference_ns_per_particle_step": ("reference kernel, ns / particle-step", 1.05),
    "fast_wall_s_per_sim_s": ("fast (sleeping), wall s / simulated s", 1.05),
    "cold_compile_reference_s": ("cold-start compile, reference [s]", 1.20),
    "cold_compile_fast_s": ("cold-start compile, fast [s]", 1.20),
    "warm_start_reference_s": ("warm-cache start, reference [s]", None),
    "warm_start_fast_s": ("warm-cache start, fast [s]", None),
    # the same in CPU time (less sensitive to other load on the machine); no verdict
    "reference_ns_per_particle_step_cpu": ("reference kernel, CPU ns / particle-step", None),
    "fast_wall_s_per_sim_s_cpu": ("fast (sleeping), CPU s / simulated s", None),
    "cold_compile_reference_cpu_s": ("cold-start compile, reference [CPU s]", None),
    "cold_compile_fast_cpu_s": ("cold-start compile, fast [CPU s]", None),
}

WHO = ("baseline", "candidate")

#: result fields that must agree for "bit-identical"
RESULT_KEYS = ("positions_sha256", "velocities_sha256", "energy", "touchdowns", "n_folds",
               "steady", "steps", "dt", "n_particles")


# --------------------------------------------------------------------------- child side
def _case(checkout: Path, case: str, fed_length_lc: float, frames: int):
    """(TOML path, overrides) of a case, the same text for both checkouts ("fast:METHOD":
    the fast case's run with another method, for bench/speed_pair.py --method)."""
    case, _, method = case.partition(":")
    if method:
        path, overrides = _case(checkout, case, fed_length_lc, frames)
        return path, overrides + [f'numerics.method="{method}"']
    if case == "reference":
        return (checkout / "examples" / "dynamic.toml",
                [f"run.fed_length_lc={fed_length_lc}", f"run.frames={frames}",
                 'numerics.method="reference"'])
    if case == "fast":
        return (checkout / "examples" / "steady.toml",
                ['run.until="length"', f"run.fed_length_lc={fed_length_lc}",
                 f"run.frames={frames}"])
    raise ValueError(case)


def _verify_import(src: Path) -> str:
    """Import sheetfold and check it (and every sheetfold module) comes from ``src``."""
    import sheetfold

    bad = []
    for name, mod in list(sys.modules.items()):
        if name == "sheetfold" or name.startswith("sheetfold."):
            f = getattr(mod, "__file__", None)
            if f is not None and not Path(f).resolve().is_relative_to(src):
                bad.append(f"{name}: {f}")
    if bad:
        raise SystemExit(f"compare_checkouts child: sheetfold not from {src}: {bad}")
    return str(Path(sheetfold.__file__).resolve())


def _analyser():
    """The fold analysis hook that ``sheetfold run`` passes to ``simulate``."""
    try:
        from sheetfold.analysis.folds import summarise_run
        return summarise_run
    except ImportError:
        pass
    try:
        from sheetfold import cli
        return cli._analyser()
    except (ImportError, AttributeError):
        return None


def _sha(a) -> str:
    import numpy as np

    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()


def _switches() -> int:
    """Involuntary context switches of this process so far (other load preempting it)."""
    try:
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw
    except (ImportError, OSError):
        return 0


def _run(checkout: Path, case: str, fed_length_lc: float, frames: int, analyse) -> dict:
    from sheetfold import config, simulate

    path, overrides = _case(checkout, case, fed_length_lc, frames)
    problem = config.load(path, overrides)
    sw0 = _switches()
    t0, c0 = time.perf_counter(), time.process_time()
    result = simulate(problem, analyse=analyse)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    switches = _switches() - sw0
    s = result.summary
    st = s["stats"]
    folds = s.get("folds", {})
    return {"case": case, "fed_length_lc": fed_length_lc, "frames": frames,
            "config": str(path), "config_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            "overrides": overrides, "status": s.get("status"), "total_seconds": total,
            "total_cpu_seconds": cpu, "cpu_fraction": cpu / total if total > 0 else math.nan,
            "involuntary_context_switches": switches,
            "ns_per_particle_step": st.get("ns_per_particle_step"),
            "wall_seconds_per_simulated_second": st.get("wall_seconds_per_simulated_second"),
            "kernel_wall_seconds": st.get("wall_seconds"),
            "simulated_seconds": st.get("simulated_seconds"), "steps": st.get("steps"),
            "dt": st.get("dt"), "n_particles": st.get("n_particles"),
            "particles_asleep": st.get("particles_asleep"),
            "positions_sha256": _sha(result.positions),
            "velocities_sha256": (_sha(result.velocities) if hasattr(result, "velocities")
                                  else None),
            "energy": s.get("energy"), "touchdowns": folds.get("touchdowns"),
            "n_folds": folds.get("n_folds"), "steady": s.get("steady")}


def child(spec: dict) -> dict:
    """One measurement in this (fresh) process; ``spec`` from :func:`child_spec`."""
    checkout = Path(spec["checkout"])
    src = (checkout / "src").resolve()
    t0, c0 = time.perf_counter(), time.process_time()
    imported = _verify_import(src)
    import_seconds, import_cpu = time.perf_counter() - t0, time.process_time() - c0
    analyse = _analyser()
    out = {"job": spec["job"], "case": spec["case"], "sheetfold_file": imported,
           "import_seconds": import_seconds, "import_cpu_seconds": import_cpu,
           "analysis_hook": analyse is not None,
           "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR")}
    if spec["job"] == "timing":
        warm = _run(checkout, spec["case"], spec["warmup_lc"], 2, analyse)
        out["warmup_seconds"] = warm["total_seconds"]
        out.update(_run(checkout, spec["case"], spec["fed_length_lc"], spec["frames"], analyse))
        # the kernel's share of CPU time, estimated with the whole call's CPU / wall fraction
        for key in ("ns_per_particle_step", "wall_seconds_per_simulated_second"):
            if out.get(key) is not None:
                out[key + "_cpu"] = out[key] * out["cpu_fraction"]
    elif spec["job"] == "startup":
        first = _run(checkout, spec["case"], spec["tiny_lc"], 2, analyse)
        again = _run(checkout, spec["case"], spec["tiny_lc"], 2, analyse)
        out.update({"first_seconds": first["total_seconds"],
                    "repeat_seconds": again["total_seconds"],
                    "compile_seconds": first["total_seconds"] - again["total_seconds"],
                    "compile_cpu_seconds": (first["total_cpu_seconds"]
                                            - again["total_cpu_seconds"]),
                    "tiny": again})
        out["repeat_identical"] = all(first[k] == again[k] for k in RESULT_KEYS)
    else:
        raise ValueError(spec["job"])
    _verify_import(src)  # modules imported lazily during the runs too
    if spec["job"] == "startup":
        out["import_plus_compile_seconds"] = import_seconds + out["compile_seconds"]
    return out


# -------------------------------------------------------------------------- parent side
def median(values: list[float]) -> float:
    v = [x for x in values if x is not None and not math.isnan(x)]
    return statistics.median(v) if v else math.nan


def ratio(candidate: float, baseline: float) -> float:
    if baseline is None or candidate is None or baseline == 0 or math.isnan(baseline):
        return math.nan
    return candidate / baseline


def summarise(baseline: list[float], candidate: list[float], limit: float | None) -> dict:
    """Medians, the ratio of medians, the median of paired ratios, and the verdict."""
    b, c = median(baseline), median(candidate)
    r = ratio(c, b)
    paired = median([ratio(y, x) for x, y in zip(baseline, candidate)])
    return {"baseline": baseline, "candidate": candidate, "baseline_median": b,
            "candidate_median": c, "ratio": r, "paired_ratio_median": paired, "limit": limit,
            "within": None if limit is None or math.isnan(r) else bool(r <= limit)}


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "NO"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.{digits}g}"
    return str(x)


def table(rows: dict[str, dict]) -> str:
    """Markdown table of the metrics' summaries (from :func:`summarise`)."""
    lines = ["| metric | baseline (median) | candidate (median) | candidate / baseline "
             "| paired ratio | limit | within |", "|---|---|---|---|---|---|---|"]
    for key, row in rows.items():
        label = METRICS.get(key, (key, None))[0]
        limit = "-" if row["limit"] is None else f"{row['limit']:.2f}"
        lines.append(f"| {label} | {_fmt(row['baseline_median'])} | "
                     f"{_fmt(row['candidate_median'])} | {_fmt(row['ratio'], 3)} | "
                     f"{_fmt(row['paired_ratio_median'], 3)} | {limit} | {_fmt(row['within'])} |")
    return "\n".join(lines)


def compare_results(baseline: list[dict], candidate: list[dict]) -> dict:
    """Bit-identity of one case's runs: across the checkouts and within each one."""
    def key(r, k):
        v = r.get(k)
        return json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else repr(v)

    def same(runs):
        return all(key(r, k) == key(runs[0], k) for r in runs for k in RESULT_KEYS)

    b, c = baseline[0], candidate[0]
    fields = {}
    for k in RESULT_KEYS:
        if k == "energy" and isinstance(b.get(k), dict) and isinstance(c.get(k), dict):
            common = sorted(set(b[k]) & set(c[k]))
            fields[k] = all(b[k][e] == c[k][e] for e in common)
        else:
            fields[k] = key(b, k) == key(c, k)
    out = {"identical": all(fields.values()), "fields": fields,
           "baseline_repeats_identical": same(baseline),
           "candidate_repeats_identical": same(candidate),
           "config_same": b.get("config_sha256") == c.get("config_sha256")}
    if isinstance(b.get("energy"), dict) and isinstance(c.get("energy"), dict):
        out["energy_keys_only_baseline"] = sorted(set(b["energy"]) - set(c["energy"]))
        out["energy_keys_only_candidate"] = sorted(set(c["energy"]) - set(b["energy"]))
    out["baseline"] = {k: b.get(k) for k in ("positions_sha256", "touchdowns", "n_folds",
                                             "steady")}
    out["candidate"] = {k: c.get(k) for k in ("positions_sha256", "touchdowns", "n_folds",
                                              "steady")}
    return out


def results_table(cases: dict[str, dict]) -> str:
    lines = ["| case | positions sha256 (baseline / candidate) | identical | differing fields "
             "| repeats identical (b / c) |", "|---|---|---|---|---|"]
    for name, c in cases.items():
        diff = ", ".join(k for k, ok in c["fields"].items() if not ok) or "-"
        lines.append(f"| {name} | {c['baseline']['positions_sha256'][:12]} / "
                     f"{c['candidate']['positions_sha256'][:12]} | {_fmt(c['identical'])} | "
                     f"{diff} | {_fmt(c['baseline_repeats_identical'])} / "
                     f"{_fmt(c['candidate_repeats_identical'])} |")
    return "\n".join(lines)


def git_info(checkout: Path) -> dict:
    def git(*a):
        r = subprocess.run(["git", "-C", str(checkout), *a], capture_output=True, text=True)
        return r.stdout.strip() if r.returncode == 0 else None

    status = git("status", "--porcelain", "--untracked-files=no")
    diff = git("diff", "HEAD") if status else None
    return {"path": str(checkout), "commit": git("rev-parse", "HEAD"),
            "uncommitted_diff_sha256": (hashlib.sha256(diff.encode()).hexdigest()
                                        if diff else None),
            "describe": git("log", "-1", "--format=%h %s"), "branch": git("rev-parse",
                                                                          "--abbrev-ref", "HEAD"),
            "dirty": bool(status) if status is not None else None}


def run_child(checkout: Path, spec: dict, cache_dir: Path, tmp: Path) -> dict:
    """Run :func:`child` in a fresh process for ``checkout``; its JSON result."""
    spec = {**spec, "checkout": str(checkout)}
    out_file = Path(tempfile.mkstemp(suffix=".json", dir=tmp)[1])
    env = dict(os.environ)
    env.update(PYTHONPATH=str(checkout / "src"), NUMBA_CACHE_DIR=str(cache_dir),
               PYTHONDONTWRITEBYTECODE="1", PYTHONNOUSERSITE="1")  # write nothing in checkouts
    env.pop("NUMBA_DISABLE_JIT", None)
    load = os.getloadavg()
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                        json.dumps(spec), "--child-out", str(out_file)],
                       cwd=tmp, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"child {spec} failed ({r.returncode}):\n{r.stdout[-2000:]}\n"
                           f"{r.stderr[-4000:]}")
    res = json.loads(out_file.read_text())
    res["process_wall_seconds"] = wall
    res["load_average_before"] = load
    return res


def plan(quick: bool, args) -> list[dict]:
    """The child jobs of one repeat, in order."""
    ref_lc = 0.5 if quick else args.ref_fed_length_lc
    fast_lc = 10.0 if quick else args.fast_fed_length_lc
    return [
        {"name": "reference", "job": "timing", "case": "reference", "fed_length_lc": ref_lc,
         "frames": 20, "warmup_lc": 0.05},
        {"name": "fast", "job": "timing", "case": "fast", "fed_length_lc": fast_lc,
         "frames": 1200 if not quick else 120, "warmup_lc": 0.1},
        {"name": "cold_reference", "job": "startup", "case": "reference",
         "tiny_lc": args.tiny_lc, "cache": "new"},
        {"name": "warm_reference", "job": "startup", "case": "reference",
         "tiny_lc": args.tiny_lc, "cache": "reuse"},
        {"name": "cold_fast", "job": "startup", "case": "fast", "tiny_lc": args.tiny_lc,
         "cache": "new"},
        {"name": "warm_fast", "job": "startup", "case": "fast", "tiny_lc": args.tiny_lc,
         "cache": "reuse"},
    ]


def _cache_files(d: Path) -> int:
    return sum(1 for p in d.rglob("*") if p.suffix in (".nbi", ".nbc"))


def aggregate(runs: dict[str, dict[str, list[dict]]]) -> tuple[dict, dict, dict, dict]:
    """(metrics, extra, results, checks) from the children's results, by job name and checkout."""
    def values(name, field):
        return {w: [r.get(field) for r in runs[name][w]] for w in WHO}

    sources = {"reference_ns_per_particle_step": ("reference", "ns_per_particle_step"),
               "fast_wall_s_per_sim_s": ("fast", "wall_seconds_per_simulated_second"),
               "cold_compile_reference_s": ("cold_reference", "compile_seconds"),
               "cold_compile_fast_s": ("cold_fast", "compile_seconds"),
               "warm_start_reference_s": ("warm_reference", "compile_seconds"),
               "warm_start_fast_s": ("warm_fast", "compile_seconds"),
               "reference_ns_per_particle_step_cpu": ("reference", "ns_per_particle_step_cpu"),
               "fast_wall_s_per_sim_s_cpu": ("fast", "wall_seconds_per_simulated_second_cpu"),
               "cold_compile_reference_cpu_s": ("cold_reference", "compile_cpu_seconds"),
               "cold_compile_fast_cpu_s": ("cold_fast", "compile_cpu_seconds")}
    metrics = {}
    for key, (name, field) in sources.items():
        v = values(name, field)
        metrics[key] = summarise(v["baseline"], v["candidate"], METRICS[key][1])
    extra = {}
    for name in ("cold_reference", "cold_fast", "warm_reference", "warm_fast"):
        for field in ("first_seconds", "import_seconds", "import_cpu_seconds",
                      "import_plus_compile_seconds", "process_wall_seconds"):
            v = values(name, field)
            extra[f"{name}_{field}"] = summarise(v["baseline"], v["candidate"], None)
    for name in ("reference", "fast"):
        for field in ("total_seconds", "process_wall_seconds"):
            v = values(name, field)
            extra[f"{name}_{field}"] = summarise(v["baseline"], v["candidate"], None)

    def result_rows(name):
        if runs[name]["baseline"][0]["job"] == "timing":
            return runs[name]["baseline"], runs[name]["candidate"]
        return ([r["tiny"] for r in runs[name]["baseline"]],
                [r["tiny"] for r in runs[name]["candidate"]])

    results = {}
    for name, label in (("reference", "reference"), ("fast", "fast"),
                        ("cold_reference", "reference tiny"), ("cold_fast", "fast tiny")):
        results[label] = compare_results(*result_rows(name))
    checks = {"cold_cache_was_empty": all(r["cache_files_before"] == 0
                                          for n in ("cold_reference", "cold_fast")
                                          for w in WHO for r in runs[n][w]),
              "cold_run_filled_cache": all(r["cache_files_after"] > 0
                                           for n in ("cold_reference", "cold_fast")
                                           for w in WHO for r in runs[n][w]),
              "sheetfold_files": {w: sorted({r["sheetfold_file"] for n in runs
                                             for r in runs[n][w]}) for w in WHO},
              "startup_repeat_identical": all(r["repeat_identical"]
                                              for n in runs for w in WHO
                                              for r in runs[n][w] if r["job"] == "startup")}
    # compilation moved into the import (eager signatures, a factory run at import) would
    # escape "first call minus repeat": flag a cold import taking 1 CPU s more than a warm one
    checks["compile_at_import"] = {
        f"{w}_{m}": median([r.get("import_cpu_seconds") for r in runs[f"cold_{m}"][w]])
        - median([r.get("import_cpu_seconds") for r in runs[f"warm_{m}"][w]]) > 1.0
        for w in WHO for m in ("reference", "fast")}
    return metrics, extra, results, checks


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="checkout of the pre-redesign commit")
    ap.add_argument("--candidate", type=Path, default=Path("."))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="1 repeat, short runs (smoke test)")
    ap.add_argument("--ref-fed-length-lc", type=float, default=3.0)
    ap.add_argument("--fast-fed-length-lc", type=float, default=100.0)
    ap.add_argument("--tiny-lc", type=float, default=0.1)
    ap.add_argument("--order", choices=("alternate", "fixed"), default="alternate")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--check", action="store_true", help="exit 1 if a limit is missed")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--child-out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        res = child(json.loads(args.child))
        args.child_out.write_text(json.dumps(res))
        return 0
    if args.baseline is None:
        ap.error("--baseline is required")
    sys.path.insert(0, str(HERE))
    from kernel import machine

    checkouts = {"baseline": args.baseline.resolve(), "candidate": args.candidate.resolve()}
    for name, path in checkouts.items():
        if not (path / "src" / "sheetfold" / "__init__.py").exists():
            ap.error(f"--{name} {path}: no src/sheetfold")
    repeat = 1 if args.quick else max(1, args.repeat)
    jobs = plan(args.quick, args)
    info = {"benchmark": "compare_checkouts (issue #10)", "command": sys.argv,
            "python": sys.executable, "quick": args.quick, "repeat": repeat,
            "order": args.order, "checkouts": {k: git_info(p) for k, p in checkouts.items()},
            "machine_start": machine(), "jobs": jobs,
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    runs: dict[str, dict[str, list]] = {j["name"]: {"baseline": [], "candidate": []}
                                        for j in jobs}
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="sheetfold-compare-") as tmpname:
        tmp = Path(tmpname)
        timing_cache = {k: tmp / f"numba-timing-{k}" for k in checkouts}
        for i in range(repeat):
            order = ["baseline", "candidate"]
            if args.order == "alternate" and i % 2:
                order.reverse()
            cold_cache: dict[str, Path] = {}
            for job in jobs:
                for who in order:
                    if job["job"] == "timing":
                        cache = timing_cache[who]
                    elif job["cache"] == "new":
                        cache = Path(tempfile.mkdtemp(prefix=f"numba-cold-{who}-", dir=tmp))
                        cold_cache[who, job["case"]] = cache
                    else:
                        cache = cold_cache[who, job["case"]]
                    before = _cache_files(cache)
                    res = run_child(checkouts[who], job, cache, tmp)
                    res["repeat"] = i
                    res["cache_files_before"] = before
                    res["cache_files_after"] = _cache_files(cache)
                    runs[job["name"]][who].append(res)
                    print(f"[{time.perf_counter() - t_start:7.1f} s] repeat {i + 1}/{repeat} "
                          f"{job['name']:>15} {who:>9}: "
                          f"{_headline(job, res)}", file=sys.stderr, flush=True)
            for (who, case), cache in cold_cache.items():
                shutil.rmtree(cache, ignore_errors=True)
    info["wall_seconds"] = time.perf_counter() - t_start
    info["machine_end"] = machine()

    metrics, extra, results, checks = aggregate(runs)
    out = {**info, "metrics": metrics, "extra": extra, "results": results, "checks": checks,
           "runs": runs}
    text = (table(metrics) + "\n\nIdentical results (final positions, velocities, energy ledger, "
            "touchdowns, fold analysis):\n\n" + results_table(results))
    c = info["checkouts"]
    print(f"baseline {c['baseline']['commit']}{' (dirty)' if c['baseline']['dirty'] else ''}, "
          f"candidate {c['candidate']['commit']}{' (dirty)' if c['candidate']['dirty'] else ''};"
          f" {repeat} repeat(s), {info['wall_seconds']:.0f} s\n")
    print(text)
    print(f"\nchecks: {json.dumps({k: v for k, v in checks.items() if k != 'sheetfold_files'})}")
    out["markdown"] = text
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    ok = (all(m["within"] is not False for m in metrics.values())
          and all(r["identical"] for r in results.values()))
    return 1 if args.check and not ok else 0


def _headline(job: dict, res: dict) -> str:
    if job["job"] == "startup":
        return (f"first {res['first_seconds']:.2f} s, repeat {res['repeat_seconds']:.3f} s, "
                f"cache files {res['cache_files_before']} -> {res['cache_files_after']}")
    if job["case"] == "reference":
        return f"{res['ns_per_particle_step']:.3g} ns/particle-step"
    return f"{res['wall_seconds_per_simulated_second']:.4g} wall s / sim s"


if __name__ == "__main__":
    sys.exit(main())
