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

Studies (``STUDIES``): ``validation`` (Appendices B, C), ``quasistatic`` (Figs. 2-3),
``dynamic`` (Figs. 4-5), ``speed-sweep`` (Fig. 6, Eq. 13), ``geometry`` (Fig. 7, Eqs. 14-15),
``phase-diagram`` (Fig. 8, Eq. 16), ``convergence`` (a0/2 and dt/2 on two cases).

Every simulation runs as a case of the sweep engine (``sheetfold.sweep``) in
``CACHE/<study>-<part>/``, all sharing ``CACHE/cases/`` (cases are identified by a hash of
their resolved configuration and the package version), so a study run again, or another
study that needs the same run, recomputes nothing; an interrupted ``reproduce`` resumes from
the cases' checkpoints.  A study's JSON holds its settings (defaults + preset + ``--set``),
the method, a0 and dt of every case, the numbers, the comparison with the paper, and the
run's bookkeeping under ``run_info``: cases run / skipped, the run's wall time, and the
cases the study ran itself with the sum of their simulation wall times
(``case_wall_seconds``: its compute time from scratch, finished cases not recomputed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import __version__, config
from ..params import ParameterError
from . import fits, paper

DEFAULT_OUT = "results"
DEFAULT_CACHE = "runs/reproduce"
PRESETS = ("full", "quick")
#: cost model of the reference kernel for --dry-run estimates (measured: 14-19 ns)
NS_PER_PARTICLE_STEP = {"reference": 16.0, "fast": 120.0, "implicit-euler": 120.0,
                        "implicit-midpoint": 150.0}

#: the paper-like sheet of examples/dynamic.toml (Table I, NOTES.md): l_c = 39.9 mm
SHEET = {"youngs_modulus": 300e6, "thickness": 100e-6, "density": 400.0}


# ----------------------------------------------------------------------------- helpers

#: The integrator of ``method = "auto"``.  The studies were run with implicit-verlet: it
#: agrees with the reference on the dynamic case within 2 % (results/dynamic.json checks
#: it), it costs the same per step as implicit-midpoint (= ``fast``, docs/methods.md) and
#: is stable up to twice the step, which the coarse ``quick`` preset needs.
STUDY_METHOD = "implicit-verlet"


def resolve_method(requested: str) -> str:
    """``auto``: :data:`STUDY_METHOD` when the package has it, else the paper's reference."""
    from ..integrators import METHODS

    if requested == "auto":
        return STUDY_METHOD if STUDY_METHOD in METHODS else "reference"
    if requested not in METHODS:
        raise ParameterError("method", requested, "auto or one of " + ", ".join(METHODS))
    return requested


def method_info(requested: str) -> dict[str, Any]:
    from ..integrators import METHODS

    used = resolve_method(requested)
    return {"requested": requested, "used": used, "implementation": METHODS[used].name,
            "available": sorted(METHODS)}


def tidy(v: float, digits: int = 4) -> float:
    """Round to ``digits`` significant digits (stable case ids, readable settings)."""
    return float(f"{float(v):.{digits}g}")


def rel(ours: float | None, theirs: float | None) -> float | None:
    if ours is None or theirs is None or theirs == 0:
        return None
    return ours / theirs - 1.0


def compare(quantity: str, ours: Any, theirs: Any, note: str = "", *, target: str = "",
            passed: bool | None = None) -> dict[str, Any]:
    """One row of the paper-vs-ours table."""
    diff = None
    if isinstance(ours, (int, float)) and isinstance(theirs, (int, float)):
        diff = ours - theirs
    return {"quantity": quantity, "paper": theirs, "ours": ours, "difference": diff,
            "relative_difference": rel(ours, theirs) if isinstance(ours, (int, float))
            and isinstance(theirs, (int, float)) else None,
            "target": target, "pass": passed, "note": note}


def _round_shape(pos: np.ndarray, l_c: float, step: int = 1) -> list[list[float]]:
    p = np.asarray(pos)[::step] / l_c
    return [[round(float(x), 4), round(float(y), 4)] for x, y in p]


def flatten(run: dict[str, Any]) -> dict[str, Any]:
    return {f"{s}.{k}": v for s, kv in run.items() for k, v in kv.items()}


def dt_for(run: dict[str, Any], dt_factor: float) -> float | str:
    """``numerics.dt`` for ``dt_factor`` x the automatic step (``"auto"`` for 1)."""
    if dt_factor == 1:
        return "auto"
    probe = dict(run)
    probe["numerics"] = {**run["numerics"], "dt": "auto"}
    return tidy(dt_factor * config.from_dict(probe).dt, 6)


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


# ----------------------------------------------------------------------------- cases

#: fold definitions a study may use (setting ``fold_definition``)
FOLD_DEFINITIONS = ("alternating", "touchdown")
REFOLD_JSON = "reproduce_folds.json"


def refold(folder: Path, steady_folds: int = 3, max_passes: int = 20
           ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The fold analysis with folds that alternate sides: (folds, steady).

    The fold analysis (``sheetfold.analysis.folds``) starts a fold at every touchdown, a new
    contact region of the sheet.  With the paper's pinned feed the descending sheet often
    lands twice on the same side (a secondary contact behind the closing one), which splits
    one fold of the alternating pattern in two.  Here a touchdown that closes a fold on the
    same side as the next one is dropped (the two are one fold), repeatedly, and the
    trajectory is analysed again with the remaining touchdowns: each fold is then the sheet
    laid between two changes of side, half a period of the pattern, which is what l_f
    measures in the paper (NOTES.md).  Same geometry, window and steady criterion as the
    fold analysis.  The result is cached in the case folder (``reproduce_folds.json``).
    """
    from ..analysis.folds import FoldTracker
    from ..io import Trajectory

    cache = Path(folder) / REFOLD_JSON
    key = {"steady_folds": steady_folds, "version": 2}
    try:
        saved = json.loads(cache.read_text())
        if saved.get("key") == key:
            return saved["folds"], saved["steady"]
    except (FileNotFoundError, json.JSONDecodeError):
        pass
    traj = Trajectory(folder)
    a0 = float(traj.attrs["spacing"])
    l_c = float(traj.attrs["gravitobending_length"])
    frames = list(traj.frames())
    t_td = np.asarray(traj.touchdown_time, dtype=float)
    i_td = np.asarray(traj.touchdown_index, dtype=np.int64)
    merged = 0
    for _ in range(max_passes):
        tracker = FoldTracker(a0, l_c)
        for t, pos in frames:
            tracker.update(t, pos, t_td, i_td)
        folds = tracker.folds()
        drop = {folds[j - 1]["last_particle"] for j in range(1, len(folds))
                if folds[j]["side"] == folds[j - 1]["side"]}
        if not drop:
            break
        keep = [n for n, i in enumerate(i_td) if int(i) not in drop]
        merged += len(i_td) - len(keep)
        t_td, i_td = t_td[keep], i_td[keep]
    steady = tail_if_unsteady(tracker.steady(k=steady_folds), folds, l_c)
    steady["touchdowns_merged"] = merged
    steady["fold_definition"] = "alternating"
    from ..io import write_json_atomic

    write_json_atomic(cache, {"key": key, "folds": folds, "steady": steady})
    return folds, steady


def tail_if_unsteady(steady: dict[str, Any], folds: list[dict[str, Any]], l_c: float,
                     fraction: float = 2 / 3) -> dict[str, Any]:
    """When the steady criterion is not met (folds that keep fluctuating by more than its
    5 %), the values over the last ``fraction`` of the complete folds after the first
    (at least 3), so that the start-up's transient folds do not bias them."""
    if steady.get("reached"):
        steady["values_over"] = "steady folds"
        return steady
    usable = [f for f in folds if f.get("complete") and f.get("index", 0) >= 1]
    n = len(usable)
    if n == 0:
        steady["values_over"] = "no complete fold"
        return steady
    keep = usable[n - min(n, max(3, math.ceil(fraction * n))):]
    out = dict(steady)
    for key in ("fold_length", "fold_width", "fold_height", "contact_length"):
        v = np.array([f[key] for f in keep], dtype=float)
        out[key] = float(v.mean())
        out[key + "_lc"] = float(v.mean() / l_c)
        if key != "contact_length":
            sd = float(v.std(ddof=1)) if len(v) > 1 else None
            out[key + "_std"] = sd
            out[key + "_std_lc"] = None if sd is None else sd / l_c
    counts = Counter(f["morphology"] for f in keep)
    out["morphology"] = max(counts, key=lambda m: (counts[m], m == keep[-1]["morphology"]))
    out["morphology_counts"] = {"line": counts.get("line", 0), "point": counts.get("point", 0)}
    out["n_folds"] = len(keep)
    out["values_over"] = (f"the last {len(keep)} of {n} complete folds (steady criterion not "
                          "met)")
    return out


@dataclass
class Case:
    """A finished case of the sweep engine: its ``cases.csv`` row and its folder.

    ``definition`` picks the folds: ``"alternating"`` (:func:`refold`) or ``"touchdown"``
    (the fold analysis' own, in ``summary.json``).
    """

    row: dict[str, Any]
    folder: Path
    assign: dict[str, Any]
    definition: str = "alternating"
    steady_folds: int = 3

    @property
    def ok(self) -> bool:
        return self.row.get("status") == "completed"

    @cached_property
    def summary(self) -> dict[str, Any]:
        try:
            return json.loads((self.folder / "summary.json").read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return {}

    @cached_property
    def _refolded(self) -> tuple[list[dict[str, Any]], dict[str, Any]]:
        if self.definition == "touchdown" or not self.ok or \
                not (self.folder / "trajectory.h5").exists():
            return ((self.summary.get("folds") or {}).get("list", []),
                    self.summary.get("steady") or {})
        return refold(self.folder, self.steady_folds)

    @property
    def steady(self) -> dict[str, Any]:
        return self._refolded[1]

    @property
    def l_c(self) -> float:
        return float(self.summary["derived"]["gravitobending_length"])

    def folds(self, complete: bool = True, skip: int = 1) -> list[dict[str, Any]]:
        """The fold dicts of the fold analysis (index >= skip; complete ones by default)."""
        out = []
        for f in self._refolded[0]:
            if f.get("index", 0) >= skip and (f.get("complete") or not complete):
                out.append(f)
        return out

    def trajectory(self):
        from ..io import Trajectory

        return Trajectory(self.folder)

    def numerics(self) -> dict[str, Any]:
        d = self.summary.get("derived", {})
        st = self.summary.get("stats", {})
        num = (self.summary.get("parameters") or {}).get("numerics", {})
        return {"method": num.get("method"), "spacing_lc": d.get("spacing_lc"),
                "dt": st.get("dt"), "dt_stable": d.get("dt_stable"),
                "dt_limiting_term": d.get("dt_limiting_term"),
                "contact_stiffness_factor": num.get("contact_stiffness_factor")}

    def compact(self) -> dict[str, Any]:
        """What a study JSON keeps of a case."""
        s = self.steady
        st = self.summary.get("stats", {})
        out = {"id": self.row.get("id"), "status": self.row.get("status"),
               "set": self.assign, **self.numerics(),
               "froude": _num(self.row.get("froude")),
               "viscosity_ratio": _num(self.row.get("viscosity_ratio")),
               "fed_length_lc": (st.get("fed_length") / self.l_c) if st.get("fed_length") and
               self.summary.get("derived") else None,
               "steps": st.get("steps"), "wall_seconds": st.get("wall_seconds"),
               "max_bending_angle_deg": st.get("max_bending_angle_deg"),
               "stop": self.summary.get("message")}
        for k in ("fold_length_lc", "fold_width_lc", "fold_height_lc", "fold_length_std_lc",
                  "fold_width_std_lc", "fold_height_std_lc", "morphology", "n_folds",
                  "reached", "steady_from_fold", "contact_length_lc"):
            out[k] = s.get(k)
        if not self.ok:
            out["error"] = self.row.get("error")
        return out


def _num(v: Any) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(v) else v


# ----------------------------------------------------------------------------- context

@dataclass
class Study:
    name: str
    title: str
    figures: str
    defaults: dict[str, Any]
    quick: dict[str, Any]
    run: Callable[["Context"], dict[str, Any]]
    plot: Callable[[dict[str, Any], Path], None]
    plan: Callable[["Context"], list[tuple[str, dict[str, Any]]]] | None = None
    needs: tuple[str, ...] = ()
    doc: str = ""


@dataclass
class Context:
    """What a study function gets: its settings and where to run and write."""

    study: Study
    settings: dict[str, Any]
    out: Path
    cache: Path
    workers: int = 1
    progress: bool = True
    overrides: list[tuple[str | None, str, Any]] = field(default_factory=list)
    preset: str = "full"
    ids: dict[str, str] = field(default_factory=dict)  #: case id -> ran / skipped / failed
    dry: bool = False
    planned: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    owner: dict[str, str] = field(default_factory=dict)  #: case id -> first study to ask for it

    def log(self, msg: str) -> None:
        if self.progress:
            print(f"[{self.study.name}] {msg}", file=sys.stderr)

    def for_study(self, name: str) -> "Context":
        """The context another study would run in (same preset, overrides, cache)."""
        study = STUDIES[name]
        return Context(study, resolve_settings(study, self.preset, self.overrides), self.out,
                       self.cache, self.workers, self.progress, self.overrides, self.preset,
                       self.ids, self.dry, self.planned, self.owner)

    def _case(self, row, folder, assign, base) -> Case:
        d = self.settings.get("fold_definition", "alternating")
        if d not in FOLD_DEFINITIONS:
            raise ParameterError("fold_definition", d, "one of " + ", ".join(FOLD_DEFINITIONS))
        k = assign.get("run.steady_folds", base.get("run", {}).get("steady_folds", 3))
        return Case(row, folder, assign, d, int(k))

    def run_cases(self, part: str, base: dict[str, Any], assigns: list[dict[str, Any]]
                  ) -> list[Case]:
        """Run (or find finished) one case per ``assigns`` entry over ``base`` through the
        sweep engine, in ``CACHE/<study>-<part>/``; returns them in the same order.

        Cases with different sets of assigned keys go into separate sweeps (a zip needs
        one set of keys).  In a dry run nothing runs: the cases are recorded in
        ``planned`` and returned as not-yet-run (status ``pending`` unless finished).
        """
        from ..sweep import spec as sp
        from ..sweep.cases import Task, case_dir, is_finished, read_record
        from ..sweep.engine import run_sweep

        assigns = [pin_method(base, a) for a in assigns]
        groups: dict[tuple[str, ...], list[int]] = {}
        for i, a in enumerate(assigns):
            groups.setdefault(tuple(sorted(a)), []).append(i)
        out: list[Case | None] = [None] * len(assigns)
        for g, (keys, idx) in enumerate(groups.items()):
            name = f"{self.study.name}-{part}" + (f"-{g}" if len(groups) > 1 else "")
            folder = self.cache / name
            if not keys:
                keys = ("run.frames",)
                for i in idx:
                    assigns[i] = {"run.frames": base["run"]["frames"]}
            axes = tuple(sp.Axis(k, k.replace(".", "_"), tuple(assigns[i][k] for i in idx))
                         for k in keys)
            spec = sp.SweepSpec(name=name, base=base, zips=[sp.ZipGroup("case", axes)],
                                text=f"sheetfold reproduce {self.study.name}: {part}")
            if self.dry:
                for i in idx:
                    run = spec.run_dict(assigns[i])
                    self.planned.append((name, run))
                    t = Task.make(run, {}, assigns[i])
                    rec = read_record(case_dir(self.cache, t.id))
                    row = {"id": t.id, "status": rec["status"] if is_finished(rec) else "pending",
                           "path": f"cases/{t.id}"}
                    out[i] = self._case(row, self.cache / "cases" / t.id, assigns[i], base)
                continue
            folder.mkdir(parents=True, exist_ok=True)
            shared = self.cache / "cases"
            shared.mkdir(parents=True, exist_ok=True)
            link = folder / "cases"
            if not link.exists():
                link.symlink_to(Path("..") / "cases", target_is_directory=True)
            ids = [Task.make(spec.run_dict(assigns[i]), {}, assigns[i]).id for i in idx]
            before = {c for c in ids if is_finished(read_record(case_dir(self.cache, c)))}
            report = run_sweep(spec, folder, workers=self.workers, progress=self.progress)
            if report.interrupted:
                raise KeyboardInterrupt
            for r in report.rows:
                self.ids.setdefault(r["id"], "skipped" if r["id"] in before else "ran")
                self.owner.setdefault(r["id"], self.study.name)
                if r["status"] != "completed":
                    self.ids[r["id"]] = "failed"
            for i, row in zip(idx, report.rows):
                out[i] = self._case(row, folder / row["path"], assigns[i], base)
        return [c for c in out if c is not None]


def pin_method(base: dict[str, Any], assign: dict[str, Any]) -> dict[str, Any]:
    """The assignment with the method named by its implementation (``fast`` ->
    ``implicit-verlet``, say) and, for any method but the reference, ``dt = "auto"``
    replaced by its value: a case's id (a hash of its configuration) then changes when
    ``fast`` is pointed at another integrator or its automatic step changes, so the cache
    never hands back a run of another method.  The reference's automatic step is a fixed
    function of the configuration and stays ``"auto"``."""
    from ..integrators import METHODS
    from ..sweep.spec import assign_keys

    a = dict(assign)
    run = assign_keys(base, a)
    m = run["numerics"].get("method", "reference")
    if m in METHODS and METHODS[m].name != m and METHODS[m].name in METHODS:
        a["numerics.method"] = m = METHODS[m].name
    if m != "reference" and run["numerics"].get("dt", "auto") == "auto":
        try:
            a["numerics.dt"] = tidy(config.from_dict(assign_keys(base, a)).dt, 6)
        except ParameterError:
            pass  # an invalid case: the engine records why
    return a


def resolve_settings(study: Study, preset: str, overrides: list[tuple[str | None, str, Any]]
                     ) -> dict[str, Any]:
    s = json.loads(json.dumps(study.defaults))
    if preset == "quick":
        s.update(json.loads(json.dumps(study.quick)))
    for target, key, value in overrides:
        if target is not None and target != study.name:
            continue
        if key in s:
            s[key] = value
        elif target == study.name:
            raise ParameterError(f"--set {target}.{key}", value,
                                 f"a setting of {study.name}: " + ", ".join(s))
    return s


def sim_base(s: dict[str, Any], *, froude: float | None = None,
             viscosity_ratio: float | None = None, fed_length_lc: float | None = None,
             frames: int | None = None) -> dict[str, Any]:
    """The run dict of a fed-sheet case from a study's settings (paper sheet by default)."""
    run = {
        "sheet": {"youngs_modulus": s.get("youngs_modulus", SHEET["youngs_modulus"]),
                  "thickness": s.get("thickness", SHEET["thickness"]),
                  "density": s.get("density", SHEET["density"]), "width": 1.0,
                  "viscosity_ratio": s.get("viscosity_ratio", 0.0)
                  if viscosity_ratio is None else viscosity_ratio},
        "feed": {"height_lc": s.get("height_lc", paper.HEIGHT_LC),
                 "froude": s.get("froude") if froude is None else froude},
        "numerics": {"method": resolve_method(s.get("method", "auto")), "dt": "auto",
                     "spacing_lc": s.get("spacing_lc", 0.1),
                     "contact_stiffness_factor": s.get("contact_stiffness_factor", 1000.0),
                     "numerical_damping": 0.0},
        "run": {"fed_length_lc": s.get("fed_length_lc") if fed_length_lc is None
                else fed_length_lc,
                "frames": int(s.get("frames", 400) if frames is None else frames)},
    }
    if s.get("until", "length") == "steady":
        run["run"]["until"] = "steady"
        run["run"]["steady_folds"] = int(s.get("steady_folds", 3))
    return run


# ----------------------------------------------------------------------------- study: validation

def run_validation(ctx: Context) -> dict[str, Any]:
    from ..params import Sheet
    from ..validation import damped_beam as db
    from ..validation import elastica as el

    s = ctx.settings
    if ctx.dry:
        return {}
    t0 = time.perf_counter()
    film = {**db.TABLE_III, "thickness": s["elastica_thickness"], "length": 1.0}
    sheet = Sheet(youngs_modulus=film["youngs_modulus"], thickness=film["thickness"],
                  density=film["density"], width=film["width"])
    ctx.log(f"Appendix B: clamped film, {s['elastica_particles']} particles")
    elastica, extras = el.validate(sheet, film["length"], s["elastica_particles"],
                                   s["elastica_end_shortening"],
                                   el.Relaxation(numerical_damping=s["elastica_lambda"]))
    ctx.log(f"Appendix C: damped beam, N = {s['beam_particles']}")
    beam, _ = db.validate(db.Beam(), s["beam_viscosities"], s["beam_particles"],
                          s["convergence_particles"], s["convergence_viscosity"])
    beam["pass"] = all(r["pass"] for r in beam["rows"] + beam["convergence"])
    comparison = []
    br = extras["branch"]
    elastica["theory_curve"] = [[round(float(d), 5), round(float(z), 5)] for d, z in
                                zip(br.end_shortening, br.deflection_h)]
    comparison.append(compare("Fig. 11: max |zeta/h error| vs shooting", elastica["max_abs_error"],
                              None, "paper: 'match very well' (graph only)",
                              target="< 1 %", passed=elastica["pass"]))
    for r in beam["rows"]:
        p = r.get("paper") or {}
        comparison.append(compare(f"Table II nu = {r['viscosity']:g}: f_d sim [Hz]",
                                  r["frequency_sim_hz"], p.get("frequency_sim_hz"),
                                  f"theory {r['frequency_theory_hz']:.4f}",
                                  target="0.5 % of theory", passed=r["pass"]))
        comparison.append(compare(f"Table II nu = {r['viscosity']:g}: zeta_1 sim",
                                  r["damping_ratio_sim"], p.get("damping_ratio_sim"),
                                  f"theory {r['damping_ratio_theory']:.6f}",
                                  target="0.5 % of theory + 1e-5", passed=r["pass"]))
    for r in beam["convergence"]:
        comparison.append(compare(f"Table IV N = {r['particles']}: zeta_1 sim",
                                  r["damping_ratio_sim"], r.get("paper_table_iv_damping_ratio_sim"),
                                  f"theory {r['damping_ratio_theory']:.6f}", passed=r["pass"]))
    return {"elastica": elastica, "damped_beam": beam,
            "pass": bool(elastica["pass"] and beam["pass"]), "comparison": comparison,
            "wall_seconds_validations": time.perf_counter() - t0,
            "note": "not fed-sheet runs: the two validations run their own chains "
                    "(sheetfold.validation), not through the sweep engine"}


# ----------------------------------------------------------------------------- study: quasistatic

def _qs_base(s: dict[str, Any], youngs_modulus: float) -> dict[str, Any]:
    run = sim_base({**s, "youngs_modulus": youngs_modulus, "viscosity_ratio": 0.0},
                   viscosity_ratio=0.0)
    num = run["numerics"]
    del num["numerical_damping"]
    if s["damping"] == "rate":
        num["numerical_damping_rate"] = s["damping_rate"]
    else:
        num["numerical_damping"] = s["damping_per_step"]
    run["numerics"]["dt"] = dt_for(run, s["dt_factor"])
    return run


def first_fold(case: Case) -> dict[str, Any]:
    """The first fold of a quasistatic run: Fig. 2's curves and w_f, h_f by every definition.

    Curve 1: the first frame with visible sideways buckling (|x| > 0.1 l_c); 2: the sheet
    first lies tangent on the ground (>= 0.3 l_c of it below the contact height); 3: the
    widest spread before the fold closes; 5: the descending sheet reaches the ground again
    (the touchdown that closes the fold; in the paper it touches itself, which, the lower
    layer lying on the ground, is the same height to within the thickness); 4: midway in
    time between 3 and 5; 6: the last frame, the closed loop settled (no self-contact here,
    so the paper's self-contact line cannot slide back to the feed plane; see
    REPRODUCTION.md).  Widths of the loop (particles 0 .. closing particle):
    ``centre`` from the midpoint of the two footprints (the fold analysis' w_f), ``feed``
    from the feed line, ``loop`` from the closing footprint, ``span`` the x extent.
    """
    from ..analysis.folds import CONTACT_HEIGHT_LC, fold_geometry

    summ = case.summary
    l_c = case.l_c
    a0 = float(summ["parameters"]["numerics"]["spacing"])
    td_t = summ["folds"]["touchdown_times"]
    td_i = summ["folds"]["touchdown_particles"]
    folds_list = summ["folds"].get("list", [])
    traj = case.trajectory()
    num = summ["parameters"]["numerics"]
    dt = float(summ["stats"]["dt"])
    out: dict[str, Any] = {"closed": bool(td_i), "l_c": l_c,
                           "damping_rate": num["numerical_damping_rate"]
                           or num["numerical_damping"] / dt}
    times = traj.time
    frames = list(traj.frames())
    t_close = float(td_t[0]) if td_i else math.inf
    last = int(td_i[0]) if td_i else None
    events: dict[str, int] = {}
    spread = []
    for k, (t, pos) in enumerate(frames):
        if t > t_close:
            break
        x = pos[:, 0] / l_c
        y = pos[:, 1] / l_c
        if "1" not in events and np.abs(x).max() > 0.1:
            events["1"] = k
        on = y < CONTACT_HEIGHT_LC
        n_on = int(np.argmax(~on)) if not on.all() else len(on)
        if "2" not in events and (n_on - 1) * a0 / l_c >= 0.3:
            events["2"] = k
        spread.append(float(np.abs(x).max()))
    if spread:
        events["3"] = int(np.argmax(spread))
    if last is not None:
        k5 = int(np.searchsorted(times, t_close - 1e-12))
        k5 = min(k5, len(frames) - 1)
        events["5"] = k5
        events["4"] = int(round(0.5 * (events.get("3", 0) + k5)))
        events["6"] = len(frames) - 1
    out["events"] = {c: {"frame": k, "time": float(times[k]),
                         "fed_length_lc": _fed_at(case, float(times[k])) / l_c}
                     for c, k in sorted(events.items())}
    out["shapes"] = {c: _round_shape(frames[k][1], l_c, 1) for c, k in sorted(events.items())}
    out["spread_max_lc"] = max(spread) if spread else None
    if last is None:
        out["fold_length_lc"] = None
        return out
    fp = (float(frames[0][1][0, 0]), float(frames[events["5"]][1][last, 0]))
    defs: dict[str, dict[str, float]] = {}
    for c in ("5", "6"):
        g = fold_geometry(frames[events[c]][1], 0, last, a0, l_c, footprints=fp)
        defs[c] = {"width_centre_lc": g["fold_width_lc"], "width_feed_lc": g["width_from_feed_lc"],
                   "width_loop_lc": g["loop_width_lc"], "span_lc": g["span_lc"],
                   "height_lc": g["fold_height_lc"], "contact_length_lc": g["contact_length_lc"],
                   "morphology": g["morphology"]}
    out["curve5"], out["curve6"] = defs["5"], defs["6"]
    out["fold_length_lc"] = last * a0 / l_c
    out["footprints_lc"] = [fp[0] / l_c, fp[1] / l_c]
    out["touchdown_time"] = t_close
    out["fed_at_close_lc"] = _fed_at(case, t_close) / l_c
    out["fed_after_close_lc"] = case.summary["stats"]["fed_length"] / l_c - out["fed_at_close_lc"]
    if folds_list:
        f0 = folds_list[0]
        out["window_mean"] = {"width_centre_lc": f0["fold_width_lc"],
                              "height_lc": f0["fold_height_lc"]}
    return out


def _fed_at(case: Case, t: float) -> float:
    """Sheet fed by time t (the ramp included)."""
    from ..feeding import feed_speed_ramp_time

    p = config.from_saved(case.summary["parameters"])
    v0 = p.feed.speed
    T = feed_speed_ramp_time(p)
    if T == 0 or t >= T:
        return v0 * (t - T / 2) if T else v0 * t
    return v0 * (t / 2 - T * math.sin(math.pi * t / T) / (2 * math.pi))


def _qs_compact(c: Case) -> dict[str, Any]:
    """A quasistatic case's record without the steady-state keys (one fold only)."""
    d = c.compact()
    for k in list(d):
        if k.startswith("fold_") or k in ("morphology", "n_folds", "reached",
                                          "steady_from_fold", "contact_length_lc"):
            d.pop(k)
    return d


def _option_variants() -> dict[str, dict[str, Any]]:
    """Each modelling option at its other value(s) than the package default."""
    from ..params import OPTION_CHOICES, Options

    out: dict[str, dict[str, Any]] = {}
    for name, (choices, paper_value, default) in OPTION_CHOICES.items():
        for c in choices:
            if c != default:
                out[f"{name} = {c}" + (" (paper)" if c == paper_value else "")] = {
                    f"numerics.{name}": c}
    if Options().contact_damping_ratio != 0:
        out["contact_damping_ratio = 0 (paper)"] = {"numerics.contact_damping_ratio": 0.0}
    return out


QS_DEFINITIONS = {
    "width_centre_lc": "far end to the midpoint of the fold's two footprints (the fold "
                       "analysis' w_f; the pattern's half-width in periodic folding)",
    "width_feed_lc": "far end to the feed line x = 0",
    "width_loop_lc": "far end to the closing footprint (the closed loop alone)",
    "span_lc": "x extent of the fold's sheet",
    "height_lc": "highest point of the fold",
}


def run_quasistatic(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    base_assigns = [{"sheet.youngs_modulus": float(E)} for E in s["youngs_moduli"]]
    base = _qs_base(s, s["youngs_moduli"][0])
    # dt: per case (dt_factor x auto) is in the base via dt_for for the first modulus only
    # when dt_factor != 1; give it per case then
    if s["dt_factor"] != 1:
        for a in base_assigns:
            a["numerics.dt"] = dt_for(_qs_base(s, a["sheet.youngs_modulus"]), s["dt_factor"])
    cases = ctx.run_cases("lc", base, base_assigns)
    variants = s["variants"]
    vbase = _qs_base(s, s["variant_youngs_modulus"])
    vlist = ctx.run_cases("variant", vbase, [dict(a) for a in variants.values()])
    vcases = dict(zip(variants, vlist))
    if ctx.dry:
        return {}
    rows = []
    for c in cases:
        d = {**_qs_compact(c), **(first_fold(c) if c.ok else {"closed": False})}
        d["youngs_modulus"] = c.assign["sheet.youngs_modulus"]
        rows.append(d)
    closed = [r for r in rows if r.get("closed")]
    l_c_mm = np.array([1e3 * r["l_c"] for r in closed])
    fits_out: dict[str, Any] = {}
    for when in ("curve6", "curve5"):
        for key in ("width_centre_lc", "width_feed_lc", "width_loop_lc", "span_lc", "height_lc"):
            y = np.array([r[when][key] * 1e3 * r["l_c"] for r in closed])
            fits_out[f"{when}.{key}"] = {"proportional": fits.fit_proportional(l_c_mm, y),
                                         "line": fits.fit_line(l_c_mm, y)}
    main_w = fits_out["curve6.width_centre_lc"]["proportional"]["slope"]
    main_h = fits_out["curve6.height_lc"]["proportional"]["slope"]
    vrows = {}
    for name, c in vcases.items():
        d = {**_qs_compact(c), **(first_fold(c) if c.ok else {"closed": False})}
        d.pop("shapes", None)
        vrows[name] = {"set": variants[name], **d}
    comparison = []
    if main_w is not None:
        comparison += [
            compare("w_f / l_c (curve 6 equivalent, centre-line width)", main_w,
                    paper.QUASISTATIC_WIDTH_LC, f"MK {paper.MK_WIDTH_LC}: "
                    f"{100 * rel(main_w, paper.MK_WIDTH_LC):+.2f} %", target="3 %",
                    passed=abs(rel(main_w, paper.QUASISTATIC_WIDTH_LC)) < 0.03),
            compare("h_f / l_c (curve 6 equivalent)", main_h, paper.QUASISTATIC_HEIGHT_LC,
                    f"MK {paper.MK_HEIGHT_LC}: {100 * rel(main_h, paper.MK_HEIGHT_LC):+.2f} %",
                    target="1 %", passed=abs(rel(main_h, paper.QUASISTATIC_HEIGHT_LC)) < 0.01)]
        for key in ("width_feed_lc", "width_loop_lc", "span_lc"):
            for when in ("curve6", "curve5"):
                v = fits_out[f"{when}.{key}"]["proportional"]["slope"]
                comparison.append(compare(f"w_f / l_c variant: {key} at {when}", v,
                                          paper.QUASISTATIC_WIDTH_LC,
                                          f"MK {100 * rel(v, paper.MK_WIDTH_LC):+.2f} %"))
        v = fits_out["curve5.height_lc"]["proportional"]["slope"]
        comparison.append(compare("h_f / l_c at curve 5 (closing touchdown)", v,
                                  paper.QUASISTATIC_HEIGHT_LC,
                                  f"MK {100 * rel(v, paper.MK_HEIGHT_LC):+.2f} %"))
    for name, v in vrows.items():
        if v.get("closed"):
            comparison.append(compare(f"variant {name}: w_f (centre, curve 6)",
                                      v["curve6"]["width_centre_lc"], paper.QUASISTATIC_WIDTH_LC,
                                      f"h_f {v['curve6']['height_lc']:.4f}; MK w "
                                      f"{100 * rel(v['curve6']['width_centre_lc'], paper.MK_WIDTH_LC):+.2f} %"))
        elif v.get("status") != "completed":
            comparison.append(compare(f"variant {name}: w_f", None, paper.QUASISTATIC_WIDTH_LC,
                                      f"case {v.get('status')} after "
                                      f"{v.get('fed_length_lc') or 0:.2f} l_c: "
                                      f"{v.get('error') or v.get('stop')}"))
        else:
            comparison.append(compare(f"variant {name}: w_f", None, paper.QUASISTATIC_WIDTH_LC,
                                      "no closed fold within the fed length "
                                      f"({v.get('fed_length_lc') or 0:.1f} l_c)"))
    return {
        "fold_width_lc": main_w, "fold_height_lc": main_h,
        "definition": "curve 6 equivalent: the first fold's closed loop, settled, at the end of "
                      "the run; w_f from the midpoint of its footprints (fold analysis w_f), "
                      "h_f its highest point; slopes of w_f, h_f [mm] against l_c [mm] through "
                      "the origin",
        "definitions": QS_DEFINITIONS,
        "fits": fits_out, "runs": rows, "variants": vrows,
        "paper": {"fold_width_lc": paper.QUASISTATIC_WIDTH_LC,
                  "fold_height_lc": paper.QUASISTATIC_HEIGHT_LC,
                  "mk_fold_width_lc": paper.MK_WIDTH_LC, "mk_fold_height_lc": paper.MK_HEIGHT_LC},
        "comparison": comparison,
    }


# ----------------------------------------------------------------------------- study: dynamic

def _dyn_run(s: dict[str, Any], froude: float, viscosity_ratio: float, fed: float,
             spacing_lc: float, dt_factor: float, frames_per_lc: float) -> dict[str, Any]:
    run = sim_base({**s, "spacing_lc": spacing_lc}, froude=froude,
                   viscosity_ratio=viscosity_ratio, fed_length_lc=fed,
                   frames=int(math.ceil(frames_per_lc * fed)))
    run["numerics"]["dt"] = dt_for(run, dt_factor)
    return run


def _steady_numbers(case: Case) -> dict[str, Any]:
    st = case.steady
    keys = ("fold_length_lc", "fold_width_lc", "fold_height_lc", "morphology",
            "fold_length_std_lc", "fold_width_std_lc", "fold_height_std_lc", "n_folds",
            "reached", "steady_from_fold", "contact_length_lc", "morphology_counts")
    return {k: st.get(k) for k in keys}


def _fold_table(case: Case) -> list[dict[str, Any]]:
    out = []
    for f in case.folds(complete=False, skip=0):
        out.append({k: f.get(k) for k in ("index", "side_name", "fold_length_lc",
                                           "fold_width_lc", "fold_height_lc",
                                           "contact_length_lc", "morphology", "complete",
                                           "touchdown_time")})
    return out


def _snapshots(case: Case, n: int) -> dict[str, Any]:
    """Fig. 4: n frames from the start to the first fold's closing; Fig. 5: the last frame."""
    summ = case.summary
    l_c = case.l_c
    traj = case.trajectory()
    td = summ["folds"]["touchdown_times"]
    t_close = float(td[0]) if td else float(traj.time[-1])
    k_close = min(int(np.searchsorted(traj.time, t_close - 1e-12)), len(traj.time) - 1)
    ks = sorted(set(int(round(v)) for v in np.linspace(0, k_close, n)))
    frames = dict((k, p) for k, (t, p) in zip(ks, traj.frames(ks)))
    first = [{"time": float(traj.time[k]), "shape": _round_shape(frames[k], l_c)} for k in ks]
    _, last = next(iter(traj.frames([len(traj.time) - 1])))
    return {"first_fold": first, "steady": {"time": float(traj.time[-1]),
                                            "shape": _round_shape(last, l_c)}}


def run_dynamic(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    run = _dyn_run(s, s["froude"], s["viscosity_ratio"], s["fed_length_lc"], s["spacing_lc"],
                   s["dt_factor"], s["frames_per_lc"])
    case = ctx.run_cases("case", run, [{}])[0]
    ref = None
    used = resolve_method(s["method"])
    if s["check_reference"] and used != "reference":
        rrun = json.loads(json.dumps(run))
        rrun["numerics"]["method"] = "reference"
        ref = ctx.run_cases("reference", rrun, [{}])[0]
    if ctx.dry:
        return {}
    if not case.ok:
        raise RuntimeError(f"the dynamic case {case.row.get('id')} {case.row.get('status')}: "
                           f"{case.row.get('error')}")
    res = _steady_numbers(case)
    lf = res["fold_length_lc"]
    comparison = [
        compare("w_f / l_c vs Eq. 15 at our l_f", res["fold_width_lc"],
                paper.eq15(lf) if lf else None, "Eq. 15 evaluated at our l_f"),
        compare("h_f / l_c vs the ~0.9 l_c plateau (line contact)", res["fold_height_lc"],
                paper.HEIGHT_PLATEAU_LC, "Sec. III E: h_f stays at the quasistatic ~0.9 l_c"),
        compare("morphology", res["morphology"], "line",
                "Fig. 5 shows a line-contact steady fold at these parameters"),
        compare("l_f / l_c", lf, None, "the paper gives no number for this case"),
    ]
    raw = case.summary.get("steady") or {}
    out = {**res, "fold_definition": s["fold_definition"],
           "touchdown_definition": {k: raw.get(k) for k in (
               "fold_length_lc", "fold_width_lc", "fold_height_lc", "fold_length_std_lc",
               "morphology", "n_folds", "reached")},
           "case": case.compact(), "folds": _fold_table(case),
           "shapes": _snapshots(case, s["snapshots"]), "comparison": comparison,
           "paper": {"froude": paper.DYNAMIC_FROUDE, "viscosity_ratio": paper.DYNAMIC_VISCOSITY_RATIO,
                     "height_lc": paper.HEIGHT_LC}}
    if ref is not None:
        r = _steady_numbers(ref)
        agree = {k: rel(res[k], r[k]) for k in ("fold_length_lc", "fold_width_lc",
                                                 "fold_height_lc")}
        se = {}
        for k in ("fold_length_lc", "fold_width_lc", "fold_height_lc"):
            sk = k.replace("_lc", "_std_lc")
            try:
                se[k] = (res[k] - r[k]) / math.sqrt(res[sk] ** 2 / res["n_folds"]
                                                    + r[sk] ** 2 / r["n_folds"])
            except (TypeError, ZeroDivisionError):
                se[k] = None
        out["reference_check"] = {"reference": r, "relative_difference": agree,
                                  "difference_in_standard_errors": se,
                                  "agrees": all(v is not None and abs(v) < s["agreement"]
                                                for v in agree.values())
                                  and r["morphology"] == res["morphology"],
                                  "tolerance": s["agreement"], "case": ref.compact()}
    return out


# ----------------------------------------------------------------------------- study: speed sweep

def lf_guess(froude: float, s: dict[str, Any]) -> float:
    """An a-priori fold length (l_c) for a case's resolution and run length only."""
    return min(s["guess_gravitational_lc"], s["guess_phi"] / froude)


def speed_case(s: dict[str, Any], froude: float) -> dict[str, Any]:
    """The per-speed numerics: a0 resolves the expected fold with ``particles_per_fold``
    particles (at most ``max_spacing_lc``), the run is capped at ``folds`` expected folds."""
    g = lf_guess(froude, s)
    a0 = tidy(min(s["max_spacing_lc"], g / s["particles_per_fold"]), 3)
    fed = tidy(max(s["min_fed_length_lc"], s["folds"] * g + s["startup_lc"]), 3)
    frames = int(math.ceil(s["frames_per_fold"] * fed / g))
    return {"feed.froude": float(froude), "numerics.spacing_lc": a0,
            "run.fed_length_lc": fed, "run.frames": frames}


def _speed_base(s: dict[str, Any]) -> dict[str, Any]:
    run = sim_base({**s, "froude": 1.0, "fed_length_lc": 10.0, "frames": 10})
    return run


def speed_sweep_cases(ctx: Context) -> list[Case]:
    s = ctx.settings
    assigns = []
    for mu in s["viscosity_ratios"]:
        for fr in s["froudes"]:
            assigns.append({"sheet.viscosity_ratio": float(mu), **speed_case(s, fr)})
    if s["dt_factor"] != 1:
        base = _speed_base(s)
        for a in assigns:
            from ..sweep.spec import assign_keys

            a["numerics.dt"] = dt_for(assign_keys(base, a), s["dt_factor"])
    return ctx.run_cases("grid", _speed_base(s), assigns)


def fit_speed_sweep(cases: list[Case], s: dict[str, Any]) -> dict[str, Any]:
    """phi(mu) (Eq. 13) and the high-speed slope per viscosity, from the steady l_f."""
    by: dict[float, list[Case]] = {}
    for c in cases:
        by.setdefault(float(c.assign["sheet.viscosity_ratio"]), []).append(c)
    phi_rows, curves = [], []
    for mu, cs in sorted(by.items()):
        pts = []
        for c in cs:
            st = c.steady
            lf = st.get("fold_length_lc")
            pts.append({"froude": c.assign["feed.froude"], "fold_length_lc": lf,
                        "fold_length_std_lc": st.get("fold_length_std_lc"),
                        "fold_width_lc": st.get("fold_width_lc"),
                        "fold_height_lc": st.get("fold_height_lc"),
                        "morphology": st.get("morphology"), "n_folds": st.get("n_folds"),
                        "reached": st.get("reached"), "status": c.row.get("status"),
                        **{k: v for k, v in c.numerics().items() if k in ("spacing_lc", "dt")},
                        "max_bending_angle_deg": c.summary.get("stats", {}).get(
                            "max_bending_angle_deg")})
        good = [p for p in pts if p["fold_length_lc"] is not None]
        fr = [p["froude"] for p in good]
        lf = [p["fold_length_lc"] for p in good]
        inert = fits.fit_inertial(fr, lf, height_lc=s["height_lc"], ratio=s["inertial_ratio"],
                                  min_points=s["min_inertial_points"])
        slope = fits.loglog_slope(fr, lf, s["slope_points"])
        mu_star = _mu_star(s)
        phi_rows.append({"viscosity_ratio": mu, "viscosity": mu * mu_star, **inert,
                         "slope": slope["slope"], "slope_se": slope["slope_se"],
                         "slope_froude": slope["froude_used"]})
        curves.append({"viscosity_ratio": mu, "viscosity": mu * mu_star, "points": pts})
    return {"phi": phi_rows, "curves": curves}


def _mu_star(s: dict[str, Any]) -> float:
    from ..params import Sheet

    sh = Sheet(youngs_modulus=s.get("youngs_modulus", SHEET["youngs_modulus"]),
               thickness=s.get("thickness", SHEET["thickness"]),
               density=s.get("density", SHEET["density"]))
    H = s["height_lc"] * sh.gravitobending_length
    return sh.density * math.sqrt(sh.gravity * H ** 3)


def run_speed_sweep(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    cases = speed_sweep_cases(ctx)
    if ctx.dry:
        return {}
    fit = fit_speed_sweep(cases, s)
    comparison = []
    for r in fit["phi"]:
        sl = r["slope"]
        comparison.append(compare(f"log-log slope at high speed, mu/mu_* = {r['viscosity_ratio']:g}",
                                  sl, paper.INERTIAL_SLOPE,
                                  f"Fr = {', '.join(f'{v:g}' for v in r['slope_froude'])}",
                                  target="10 %", passed=None if sl is None else
                                  abs(sl / paper.INERTIAL_SLOPE - 1) < 0.1))
        comparison.append(compare(f"phi(mu), mu/mu_* = {r['viscosity_ratio']:g}", r["phi"], None,
                                  f"fit over Fr = {', '.join(f'{v:g}' for v in r['froude_used'])} "
                                  f"(inertial: V0^2/(g l_f) >= {s['inertial_ratio']:g}: "
                                  f"{r['regime_ok']}); paper gives no phi values"))
    slopes = [r["slope"] for r in fit["phi"] if r["slope"] is not None]
    return {"phi": fit["phi"], "curves": fit["curves"],
            "slope": float(np.mean(slopes)) if slopes else None,
            "slope_target": paper.INERTIAL_SLOPE,
            "mu_star": _mu_star(s),
            "cases": [c.compact() for c in cases], "comparison": comparison,
            "note": "Fig. 6's points are not given numerically: only the law (Eq. 13, slope -1) "
                    "is overlaid, with our phi"}


# ----------------------------------------------------------------------------- study: geometry

def geometry_data(ctx: Context) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(per-case steady points, per-fold points) from the source studies' cases."""
    s = ctx.settings
    cases: list[tuple[str, Case]] = []
    if "speed-sweep" in s["sources"]:
        cases += [("speed-sweep", c) for c in speed_sweep_cases(ctx.for_study("speed-sweep"))]
    if "dynamic" in s["sources"]:
        d = ctx.for_study("dynamic")
        ds = d.settings
        cases.append(("dynamic", d.run_cases("case", _dyn_run(
            ds, ds["froude"], ds["viscosity_ratio"], ds["fed_length_lc"], ds["spacing_lc"],
            ds["dt_factor"], ds["frames_per_lc"]), [{}])[0]))
    if "phase-diagram" in s["sources"]:
        pd = ctx.for_study("phase-diagram")
        done = phase_cases_done(pd)
        for c in done:
            ctx.ids.setdefault(c.row["id"], "skipped")
        cases += [("phase-diagram", c) for c in done]
    pts, fold_pts = [], []
    seen = set()
    for src, c in cases:
        if ctx.dry or not c.ok or c.row["id"] in seen:
            continue
        seen.add(c.row["id"])
        st = c.steady
        angle = c.summary.get("stats", {}).get("max_bending_angle_deg")
        base = {"source": src, "id": c.row["id"],
                "froude": _num(c.summary["derived"]["froude"]),
                "viscosity_ratio": _num(c.summary["derived"]["viscosity_ratio"]),
                "spacing_lc": c.summary["derived"]["spacing_lc"], "max_bending_angle_deg": angle}
        if st.get("fold_length_lc") is not None:
            pts.append({**base, **{k: st.get(k) for k in (
                "fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc",
                "morphology", "n_folds", "reached", "fold_length_std_lc")}})
        for f in c.folds():
            fold_pts.append({**base, "index": f["index"], **{k: f.get(k) for k in (
                "fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc",
                "morphology")}})
    return pts, fold_pts


def fit_geometry(points: list[dict[str, Any]], fold_points: list[dict[str, Any]],
                 line_contact_lc: float = 0.5) -> dict[str, Any]:
    """Eqs. 14-15 and l_fc from the steady points (one per run, like the paper's symbols);
    l_fc also from every fold."""
    lf = np.array([p["fold_length_lc"] for p in points], dtype=float)
    w = np.array([p["fold_width_lc"] for p in points], dtype=float)
    h = np.array([p["fold_height_lc"] for p in points], dtype=float)
    c = np.array([p.get("contact_length_lc") if p.get("contact_length_lc") is not None
                  else np.nan for p in points], dtype=float)
    morph = [p["morphology"] for p in points]
    point = np.array([m == "point" for m in morph])
    line = np.array([m == "line" for m in morph])
    eq15 = fits.fit_line(lf, w)
    eq14 = fits.fit_line(lf[point], h[point]) if point.any() else fits.fit_line([], [])
    plateau = float(h[line].mean()) if line.any() else None
    crit = fits.critical_fold_length(lf, c, morph, h, line_contact_lc=line_contact_lc,
                                     point_fit=eq14, plateau=plateau)
    flf = np.array([p["fold_length_lc"] for p in fold_points], dtype=float)
    fc = np.array([p["contact_length_lc"] for p in fold_points], dtype=float)
    fm = [p["morphology"] for p in fold_points]
    crit_folds = fits.critical_fold_length(flf, fc, fm, line_contact_lc=line_contact_lc)
    # the paper marks l_fc on Fig. 7(a) where h_f leaves its plateau ("below l_fc, h_f starts
    # decreasing and the morphology changes"): the primary value; the contact-length and
    # class-boundary measures are kept beside it
    primary = crit["height_intersection"] or crit_folds["contact_extrapolation"] \
        or crit["contact_extrapolation"] or crit["class_boundary"]
    return {"m": eq14["slope"], "n": eq14["intercept"], "p": eq15["slope"], "q": eq15["intercept"],
            "eq14_fit": eq14, "eq15_fit": eq15, "height_plateau_lc": plateau,
            "height_plateau_std_lc": float(h[line].std(ddof=1)) if line.sum() > 1 else None,
            "critical_fold_length_lc": primary, "critical": {"steady_points": crit,
                                                             "folds": crit_folds}}


def line_differences(g: dict[str, Any]) -> dict[str, Any]:
    """How far our Eq. 14/15 lines are from the paper's over the range they describe."""
    out: dict[str, Any] = {"eq14_max_rel": None, "eq15_max_rel": None, "eq15_range": [1, None]}
    if g.get("m") is not None:
        x = np.linspace(1.0, g.get("critical_fold_length_lc") or paper.CRITICAL_FOLD_LENGTH_LC, 50)
        out["eq14_max_rel"] = float(np.max(np.abs((g["m"] * x + g["n"]) / paper.eq14(x) - 1)))
    if g.get("p") is not None:
        hi = g["eq15_fit"].get("x_max") or 10.0
        x = np.linspace(1.0, hi, 50)
        out["eq15_max_rel"] = float(np.max(np.abs((g["p"] * x + g["q"]) / paper.eq15(x) - 1)))
        out["eq15_range"] = [1.0, hi]
    return out


def run_geometry(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    pts, fold_pts = geometry_data(ctx)
    if ctx.dry:
        return {}
    g = fit_geometry(pts, fold_pts, s["line_contact_lc"])

    def pc(v, t, what, tol=0.2):
        return compare(what, v, t, target=f"{100 * tol:g} %",
                       passed=None if v is None else abs(v / t - 1) < tol)

    lines = line_differences(g)
    e14, e15 = g["eq14_fit"], g["eq15_fit"]

    def se(f, k):
        v = f.get(k + "_se")
        return f"{v:.3g}" if v is not None else "-"

    comparison = [
        pc(g["m"], paper.M, "m (Eq. 14, point-contact h_f slope)"),
        pc(g["n"], paper.N, "n (Eq. 14 intercept)"),
        pc(g["p"], paper.P, "p (Eq. 15, w_f slope)"),
        pc(g["q"], paper.Q, "q (Eq. 15 intercept)"),
        pc(g["critical_fold_length_lc"], paper.CRITICAL_FOLD_LENGTH_LC,
           "l_fc / l_c (where the Eq. 14 line meets the line-contact h_f plateau)"),
        compare("h_f plateau above l_fc", g["height_plateau_lc"], paper.HEIGHT_PLATEAU_LC,
                "paper: ~0.9 l_c"),
    ]
    comparison[0]["note"] = (f"fit over {e14['n']} point-contact runs, l_f = {e14['x_min']:.2g}-"
                             f"{e14['x_max']:.2g} l_c, SE {se(e14, 'slope')}; the paper's own line "
                             f"through its l_fc = 4.65 and ~0.9 plateau with n = 0.05 has m = "
                             f"{(paper.HEIGHT_PLATEAU_LC - paper.N) / paper.CRITICAL_FOLD_LENGTH_LC:.3f}")
    comparison[1]["note"] = (f"SE {se(e14, 'intercept')}; the two h_f lines differ by at most "
                             f"{100 * lines['eq14_max_rel']:.1f} % over l_f = 1 l_c .. l_fc")
    comparison[2]["note"] = (f"fit over {e15['n']} runs, l_f = {e15['x_min']:.2g}-{e15['x_max']:.2g}"
                             f" l_c, SE {se(e15, 'slope')}")
    comparison[3]["note"] = (f"SE {se(e15, 'intercept')}; the two w_f lines differ by at most "
                             f"{100 * lines['eq15_max_rel']:.1f} % over l_f = 1 .. "
                             f"{lines['eq15_range'][1]:.3g} l_c")
    for name, v in (("contact length of line folds extrapolated to 0 (every fold)",
                     g["critical"]["folds"]["contact_extrapolation"]),
                    ("contact length extrapolated to 0 (steady points)",
                     g["critical"]["steady_points"]["contact_extrapolation"]),
                    ("class boundary (steady points)",
                     g["critical"]["steady_points"]["class_boundary"]),
                    ("class boundary (folds)", g["critical"]["folds"]["class_boundary"])):
        comparison.append(compare(f"l_fc / l_c variant: {name}", v,
                                  paper.CRITICAL_FOLD_LENGTH_LC))
    return {**{k: g[k] for k in ("m", "n", "p", "q", "critical_fold_length_lc",
                                 "height_plateau_lc", "height_plateau_std_lc")},
            "critical_fold_length_definition": "where the point-contact fit h_f = m l_f + n "
            "meets the mean h_f of the line-contact runs (Fig. 7a: h_f leaves its plateau)",
            "line_differences": lines,
            "fits": {"eq14": g["eq14_fit"], "eq15": g["eq15_fit"]}, "critical": g["critical"],
            "points": pts, "fold_points": fold_pts,
            "paper": {"m": paper.M, "n": paper.N, "p": paper.P, "q": paper.Q,
                      "critical_fold_length_lc": paper.CRITICAL_FOLD_LENGTH_LC},
            "comparison": comparison}


# ----------------------------------------------------------------------------- study: phase diagram

def _point(case: Case) -> bool | None:
    st = case.steady
    if not case.ok or not st.get("morphology"):
        return None
    return st["morphology"] == "point"


def phase_brackets(ctx: Context) -> dict[float, dict[str, Any]]:
    """Run the bisections; per viscosity: the bracket history and the cases."""
    s = ctx.settings
    sp_ctx = ctx.for_study("speed-sweep")
    sps = sp_ctx.settings
    seeds: dict[float, tuple[float, float]] = {}
    groups: dict[float, dict[str, Any]] = {}
    seed_cases = speed_sweep_cases(sp_ctx) if s["seed_from_speed_sweep"] else []
    for mu in s["viscosity_ratios"]:
        mu = float(mu)
        mine = [c for c in seed_cases if float(c.assign["sheet.viscosity_ratio"]) == mu]
        lo, hi = s["lo"], s["hi"]
        if mine and not ctx.dry:
            known = sorted((c.assign["feed.froude"], _point(c)) for c in mine)
            line = [f for f, p in known if p is False]
            pt = [f for f, p in known if p is True]
            if line and pt and max(line) < min(pt):
                lo, hi = max(line), min(pt)
        seeds[mu] = (lo, hi)
        groups[mu] = {"viscosity_ratio": mu, "lo": lo, "hi": hi, "history": [],
                      "status": "running", "seeded": (lo, hi) != (s["lo"], s["hi"])}
    # the bracket ends (speed-sweep cases when seeded: cached)
    for rnd in range(s["max_rounds"] + 1):
        todo = []
        for mu, g in groups.items():
            if g["status"] != "running":
                continue
            if rnd == 0:
                todo += [(mu, g["lo"]), (mu, g["hi"])]
            else:
                todo.append((mu, tidy(math.sqrt(g["lo"] * g["hi"]), 6)))
        if not todo:
            break
        assigns = [{"sheet.viscosity_ratio": mu, **speed_case(sps, fr)} for mu, fr in todo]
        cs = ctx.run_cases(f"bisect{rnd}", _speed_base(sps), assigns)
        if ctx.dry:
            # estimate the rest: rounds to converge from each bracket
            for mu, g in groups.items():
                n = max(0, math.ceil(math.log2(math.log(g["hi"] / g["lo"]) /
                                               math.log(1 + s["rtol"]))))
                for _ in range(n):
                    run = __import__("sheetfold.sweep.spec", fromlist=["x"]).assign_keys(
                        _speed_base(sps), {"sheet.viscosity_ratio": mu,
                                           **speed_case(sps, math.sqrt(g["lo"] * g["hi"]))})
                    ctx.planned.append((f"{ctx.study.name}-bisect (estimated)", run))
            return groups
        for (mu, fr), c in zip(todo, cs):
            g = groups[mu]
            p = _point(c)
            g["history"].append({"froude": fr, "point": p, "id": c.row["id"],
                                 "fold_length_lc": c.steady.get("fold_length_lc"),
                                 "morphology": c.steady.get("morphology"), **c.numerics()})
            g.setdefault("cases", []).append(c)
            if p is None:
                g["status"] = "failed"
                g["message"] = f"case at Fr = {fr:g} has no morphology ({c.row.get('status')})"
        for mu, g in groups.items():
            if g["status"] != "running":
                continue
            h = {e["froude"]: e["point"] for e in g["history"]}
            if rnd == 0:
                if h[g["lo"]] == h[g["hi"]]:
                    g["status"] = "no_transition"
                    g["message"] = (f"morphology {'point' if h[g['lo']] else 'line'} at both "
                                    f"Fr = {g['lo']:g} and {g['hi']:g}")
                    continue
                if h[g["lo"]]:
                    g["status"] = "inverted"
                    g["message"] = "point contact at the low end, line at the high end"
                    continue
            else:
                mid = g["history"][-1]["froude"]
                if h[mid]:
                    g["hi"] = mid
                else:
                    g["lo"] = mid
            if g["hi"] / g["lo"] - 1 <= s["rtol"]:
                g["status"] = "converged"
    for g in groups.values():
        if g["status"] == "running":
            g["status"] = "max_rounds"
    return groups


def phase_cases_done(ctx: Context) -> list[Case]:
    """The phase-diagram's finished cases (for the geometry study), without running more."""
    out = []
    try:
        from ..sweep.cases import read_record
    except ImportError:
        return out
    import csv as _csv

    for table in sorted(ctx.cache.glob(f"{ctx.study.name}-bisect*/cases.csv")):
        for row in _csv.DictReader(table.open()):
            rec = read_record(ctx.cache / "cases" / row["id"])
            if rec and rec.get("status") == "completed":
                out.append(ctx._case(row, ctx.cache / "cases" / row["id"], rec.get("assign", {}),
                                     {"run": {"steady_folds": ctx.for_study("speed-sweep")
                                              .settings.get("steady_folds", 3)}}))
    return out


def run_phase_diagram(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    groups = phase_brackets(ctx)
    if ctx.dry:
        return {}
    sp_ctx = ctx.for_study("speed-sweep")
    sweep = fit_speed_sweep(speed_sweep_cases(sp_ctx), sp_ctx.settings)
    table = [(r["viscosity_ratio"], r["phi"]) for r in sweep["phi"] if r["phi"] is not None]
    gctx = ctx.for_study("geometry")
    lfc_ours = fit_geometry(*geometry_data(gctx), gctx.settings["line_contact_lc"]
                            )["critical_fold_length_lc"]
    rows = []
    for mu, g in groups.items():
        ok = g["status"] in ("converged", "max_rounds")
        vc = math.sqrt(g["lo"] * g["hi"]) if ok else None
        phi, inside = fits.interp_phi(mu, table) if table else (None, False)
        curve = next((cv for cv in sweep["curves"] if cv["viscosity_ratio"] == mu), None)
        vc_curve = None
        if curve:
            pts = [p for p in curve["points"] if p["fold_length_lc"]]
            if len(pts) >= 2:
                vc_curve = fits.crossing([p["froude"] for p in pts],
                                         [p["fold_length_lc"] for p in pts],
                                         paper.CRITICAL_FOLD_LENGTH_LC)
        rows.append({"viscosity_ratio": mu, "viscosity": mu * _mu_star(sp_ctx.settings),
                     "critical_froude_sim": vc, "bracket": [g["lo"], g["hi"]],
                     "status": g["status"], "message": g.get("message", ""),
                     "seeded_from_speed_sweep": g["seeded"],
                     "phi": phi, "phi_interpolated_inside_fit": inside,
                     "critical_froude_eq16": paper.eq16(phi) if phi else None,
                     "critical_froude_eq16_our_lfc": paper.eq16(phi, lfc_ours)
                     if phi and lfc_ours else None,
                     "critical_froude_from_speed_curve": vc_curve,
                     "history": g["history"]})
    comparison = []
    for r in rows:
        comparison.append(compare(f"V_c/sqrt(gH), mu/mu_* = {r['viscosity_ratio']:g}: sim vs Eq. 16",
                                  r["critical_froude_sim"], r["critical_froude_eq16"],
                                  "Eq. 16 with our phi(mu) (the paper's phi is not given); "
                                  f"bisection {r['status']}"))
    return {"rows": rows, "critical_fold_length_lc_ours": lfc_ours,
            "predicate": "steady morphology == 'point' (fold analysis: contact length < "
                         "0.5 l_c)", "comparison": comparison,
            "note": "Fig. 8's simulated points are not given numerically; Eq. 16 is overlaid "
                    "with our phi(mu)"}


# ----------------------------------------------------------------------------- study: convergence

def run_convergence(ctx: Context) -> dict[str, Any]:
    s = ctx.settings
    out_cases = {}
    for name, c in s["cases"].items():
        runs = {}
        for var, (fa, fd) in {"base": (1.0, 1.0), "a0/2": (0.5, 1.0), "dt/2": (1.0, 0.5)}.items():
            runs[var] = _dyn_run(s, c["froude"], c["viscosity_ratio"], c["fed_length_lc"],
                                 tidy(c["spacing_lc"] * fa, 4), fd, c["frames_per_lc"])
            if var == "dt/2":
                # half of the base case's dt (at the base spacing), not of the auto dt
                runs[var]["numerics"]["dt"] = tidy(0.5 * _dt_of(runs["base"]), 6)
        cases = {var: ctx.run_cases(f"{name}-{var.replace('/', '')}", run, [{}])[0]
                 for var, run in runs.items()}
        out_cases[name] = cases
    if ctx.dry:
        return {}
    results = {}
    comparison = []
    ok_all = True
    keys = ("fold_length_lc", "fold_width_lc", "fold_height_lc")
    for name, cases in out_cases.items():
        vals = {var: _fold_stats(c, s["skip_folds"]) for var, c in cases.items()}
        base = vals["base"]
        changes = {}
        for var in ("a0/2", "dt/2"):
            changes[var] = {k: rel(vals[var][k], base[k]) for k in keys}
            changes[var]["in_standard_errors"] = {
                k: _in_se(vals[var], base, k) for k in keys}
            changes[var]["morphology_same"] = vals[var]["morphology"] == base["morphology"]
        passed = all(ch[k] is not None and abs(ch[k]) < s["tolerance"]
                     for ch in changes.values() for k in keys)
        ok_all &= passed
        results[name] = {"settings": s["cases"][name], "values": vals, "changes": changes,
                         "pass": passed,
                         "numerics": {var: c.numerics() for var, c in cases.items()},
                         "cases": {var: c.compact() for var, c in cases.items()}}
        for var, ch in changes.items():
            for k in keys:
                v = ch[k]
                z = ch["in_standard_errors"][k]
                comparison.append(compare(
                    f"{name}: {var} change of {k}", v, None,
                    f"{'-' if z is None else f'{z:+.1f}'} standard errors of the difference; base "
                    f"{base[k]:.4g} over {base['n']} folds", target=f"< {100 * s['tolerance']:g} %",
                    passed=None if v is None else abs(v) < s["tolerance"]))
    return {"cases": results, "pass": ok_all, "tolerance": s["tolerance"],
            "comparison": comparison}


def _fold_stats(case: Case, skip: int) -> dict[str, Any]:
    """Mean, standard deviation and standard error of l_f, w_f, h_f over every complete fold
    with index >= skip (the same folds for every variant: no steady-state selection)."""
    fs = case.folds(skip=skip)
    out: dict[str, Any] = {"n": len(fs), "skip": skip}
    for k in ("fold_length_lc", "fold_width_lc", "fold_height_lc", "contact_length_lc"):
        v = np.array([f[k] for f in fs], dtype=float)
        out[k] = float(v.mean()) if len(v) else None
        sd = float(v.std(ddof=1)) if len(v) > 1 else None
        out[k.replace("_lc", "_std_lc")] = sd
        out[k.replace("_lc", "_se_lc")] = sd / math.sqrt(len(v)) if sd is not None else None
    c = Counter(f["morphology"] for f in fs)
    out["morphology"] = c.most_common(1)[0][0] if c else None
    out["morphology_counts"] = dict(c)
    return out


def _in_se(a: dict[str, Any], b: dict[str, Any], k: str) -> float | None:
    sk = k.replace("_lc", "_se_lc")
    try:
        return (a[k] - b[k]) / math.sqrt(a[sk] ** 2 + b[sk] ** 2)
    except (TypeError, ZeroDivisionError):
        return None


def _dt_of(run: dict[str, Any]) -> float:
    return config.from_dict(run).dt


# ----------------------------------------------------------------------------- registry

def _plots():
    from . import figures

    return figures


STUDIES: dict[str, Study] = {}


def _register(study: Study) -> None:
    STUDIES[study.name] = study


_register(Study(
    "validation", "Appendix validations: elastica (Fig. 11), damped beam (Tables II-IV)",
    "Fig. 11, Tables II-IV",
    defaults={"elastica_particles": 201, "elastica_thickness": 0.025,
              "elastica_end_shortening": None, "elastica_lambda": 0.001,
              "beam_particles": 51, "beam_viscosities": [0.0, 10.0, 2000.0, 4000.0, 8000.0],
              "convergence_particles": [21, 51, 71], "convergence_viscosity": 2000.0},
    quick={"elastica_particles": 41, "elastica_end_shortening": [0.05, 0.3],
           "beam_particles": 21, "beam_viscosities": [0.0, 2000.0],
           "convergence_particles": []},
    run=run_validation, plot=lambda r, p: _plots().plot_validation(r, p)))

_register(Study(
    "quasistatic", "Quasistatic first fold (curves 1-6) and w_f, h_f vs l_c", "Figs. 2-3",
    defaults={"froude": paper.QUASISTATIC_FROUDE, "height_lc": paper.HEIGHT_LC,
              "spacing_lc": 0.1, "contact_stiffness_factor": 1000.0, "dt_factor": 1.0,
              "method": "auto", "damping": "rate", "damping_rate": 20.0,
              "damping_per_step": paper.QUASISTATIC_LAMBDA,
              "youngs_moduli": [100e6, 200e6, 400e6, 600e6], "thickness": 100e-6,
              "density": 400.0, "fed_length_lc": 12.0, "frames": 600,
              "variant_youngs_modulus": 300e6,
              "variants": {
                  "reference method": {"numerics.method": "reference"},
                  "lambda = 0.001/step, reference method, k_c = 10 k_a (drag 1.7e3/s)": {
                      "numerics.method": "reference", "numerics.numerical_damping": 0.001,
                      "numerics.contact_stiffness_factor": 10.0},
                  "lambda = 0.001/step with the fast method (drag lambda/dt = 50/s)": {
                      "numerics.numerical_damping": 0.001},
                  "damping rate 5/s": {"numerics.numerical_damping_rate": 5.0},
                  "damping rate 100/s": {"numerics.numerical_damping_rate": 100.0},
                  "damping rate 300/s": {"numerics.numerical_damping_rate": 300.0},
                  "Fr = 0.005": {"feed.froude": 0.005},
                  "Fr = 0.02": {"feed.froude": 0.02},
                  "Fr = 0.05": {"feed.froude": 0.05},
                  "a0 = 0.05 l_c": {"numerics.spacing_lc": 0.05},
                  "k_c = 100 k_a": {"numerics.contact_stiffness_factor": 100.0},
                  "H = 12 l_c": {"feed.height_lc": 12.0},
                  **_option_variants()}},
    quick={"froude": 0.1, "spacing_lc": 0.13, "contact_stiffness_factor": 10.0,
           "youngs_moduli": [200e6, 400e6], "fed_length_lc": 10.0, "frames": 60,
           "variants": {"k_c = 20 k_a": {"numerics.contact_stiffness_factor": 20.0}}},
    run=run_quasistatic, plot=lambda r, p: _plots().plot_quasistatic(r, p)))

_register(Study(
    "dynamic", "The dynamic case: first fold and steady state", "Figs. 4-5",
    defaults={"froude": paper.DYNAMIC_FROUDE, "viscosity_ratio": paper.DYNAMIC_VISCOSITY_RATIO,
              "height_lc": paper.HEIGHT_LC, "spacing_lc": 0.1,
              "contact_stiffness_factor": 1000.0, "dt_factor": 1.0, "method": "auto",
              "fed_length_lc": 100.0, "frames_per_lc": 12.0, "snapshots": 6,
              "fold_definition": "alternating", "check_reference": True, "agreement": 0.02},
    quick={"spacing_lc": 0.13, "contact_stiffness_factor": 10.0, "fed_length_lc": 22.0,
           "frames_per_lc": 6.0, "froude": 0.8},
    run=run_dynamic, plot=lambda r, p: _plots().plot_dynamic(r, p)))

_SPEED_DEFAULTS = {
    # mu = 0, 250, 500, 1000, 2000 Pa s for the paper-like sheet (mu_* = 270 Pa s): Table I
    "viscosity_ratios": [0.0, 0.925, 1.85, 3.7, 7.4],
    "froudes": [0.1, 0.14, 0.2, 0.28, 0.4, 0.56, 0.8, 1.1, 1.6, 2.2, 3.2, 4.5],
    "height_lc": paper.HEIGHT_LC, "method": "auto", "contact_stiffness_factor": 1000.0,
    "dt_factor": 1.0, "max_spacing_lc": 0.1, "particles_per_fold": 40,
    "guess_phi": 4.5, "guess_gravitational_lc": 8.5, "folds": 12, "startup_lc": 10.0,
    "min_fed_length_lc": 30.0, "frames_per_fold": 30, "until": "steady", "steady_folds": 4,
    "inertial_ratio": 10.0, "min_inertial_points": 2, "slope_points": 3,
    "fold_definition": "alternating"}

_register(Study(
    "speed-sweep", "l_f vs V0 for four viscosities; Eq. 13 and phi(mu)", "Fig. 6",
    defaults=dict(_SPEED_DEFAULTS),
    quick={"viscosity_ratios": [0.0, 2.0], "froudes": [0.7, 1.0, 1.4, 2.0],
           "contact_stiffness_factor": 10.0, "max_spacing_lc": 0.13, "particles_per_fold": 16,
           "folds": 8, "startup_lc": 6.0, "min_fed_length_lc": 16.0, "frames_per_fold": 12,
           "steady_folds": 3, "inertial_ratio": 2.0},
    run=run_speed_sweep, plot=lambda r, p: _plots().plot_speed_sweep(r, p)))

_register(Study(
    "phase-diagram", "Critical speed V_c vs viscosity; Eq. 16", "Fig. 8",
    defaults={"viscosity_ratios": [0.0, 0.925, 1.85, 3.7, 5.55, 7.4], "lo": 0.28, "hi": 4.5,
              "rtol": 0.05, "max_rounds": 8, "seed_from_speed_sweep": True,
              "fold_definition": "alternating"},
    quick={"viscosity_ratios": [0.0, 2.0], "lo": 0.7, "hi": 2.0, "rtol": 0.2, "max_rounds": 2},
    run=run_phase_diagram, plot=lambda r, p: _plots().plot_phase_diagram(r, p),
    needs=("speed-sweep",)))

_register(Study(
    "geometry", "h_f, w_f vs l_f from all runs; Eqs. 14-15 and l_fc", "Fig. 7",
    defaults={"sources": ["speed-sweep", "dynamic", "phase-diagram"], "line_contact_lc": 0.5},
    quick={"sources": ["speed-sweep"]},
    run=run_geometry, plot=lambda r, p: _plots().plot_geometry(r, p), needs=("speed-sweep",)))

_register(Study(
    "convergence", "Halving a0 and dt: the dynamic case and a point-contact case", "-",
    defaults={"method": "auto", "contact_stiffness_factor": 1000.0, "height_lc": paper.HEIGHT_LC,
              "tolerance": 0.02, "fold_definition": "alternating", "skip_folds": 3,
              "cases": {"dynamic": {"froude": 0.5, "viscosity_ratio": 2.0, "spacing_lc": 0.1,
                                    "fed_length_lc": 150.0, "frames_per_lc": 12.0},
                        "point": {"froude": 1.5, "viscosity_ratio": 2.0, "spacing_lc": 0.1,
                                  "fed_length_lc": 120.0, "frames_per_lc": 20.0}}},
    quick={"contact_stiffness_factor": 10.0, "skip_folds": 1,
           "cases": {"point": {"froude": 1.4, "viscosity_ratio": 2.0, "spacing_lc": 0.13,
                               "fed_length_lc": 12.0, "frames_per_lc": 10.0}}},
    run=run_convergence, plot=lambda r, p: _plots().plot_convergence(r, p)))

ORDER = list(STUDIES)


# ----------------------------------------------------------------------------- running

def run_study(name: str, *, out: Path | str = DEFAULT_OUT, cache: Path | str = DEFAULT_CACHE,
              preset: str = "full", overrides: list[tuple[str | None, str, Any]] | None = None,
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
                        **own_case_time(ctx, name),
                        "cache": str(cache),
                        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}}
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / f"{name}.json", doc)
    if figure:
        study.plot(doc, out / f"{name}.png")
    return doc


def own_case_time(ctx: Context, name: str) -> dict[str, Any]:
    """The cases this study ran itself (not those it read from another study) and the sum of
    their simulation wall times (``stats.wall_seconds`` of each case, cumulative over resumes;
    whether they ran now or earlier), in total and per method."""
    by: dict[str, dict[str, Any]] = {}
    for cid, owner in ctx.owner.items():
        if owner != name:
            continue
        try:
            summ = json.loads((ctx.cache / "cases" / cid / "summary.json").read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            summ = {}
        m = ((summ.get("parameters") or {}).get("numerics") or {}).get("method") or "unknown"
        e = by.setdefault(m, {"cases": 0, "wall_seconds": 0.0})
        e["cases"] += 1
        e["wall_seconds"] += float((summ.get("stats") or {}).get("wall_seconds") or 0.0)
    return {"own_cases": sum(e["cases"] for e in by.values()),
            "case_wall_seconds": sum(e["wall_seconds"] for e in by.values()),
            "case_wall_seconds_by_method": dict(sorted(by.items()))}


def dry_run(name: str, *, cache: Path | str = DEFAULT_CACHE, preset: str = "full",
            overrides=None, ns: float | None = None, out: Path | str = DEFAULT_OUT
            ) -> dict[str, Any]:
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


def _parse_set(items: list[str]) -> list[tuple[str | None, str, Any]]:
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


def comparison_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The markdown table of every ``folder/*.json`` comparison (REPRODUCTION.md)."""
    lines = ["| study | quantity | paper | ours | difference | target | result | note |",
             "|---|---|---|---|---|---|---|---|"]

    def f(v):
        if v is None:
            return "-"
        if isinstance(v, bool):
            return str(v)
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    for name in ORDER:
        path = Path(folder) / f"{name}.json"
        if not path.exists():
            lines.append(f"| {name} | (not run: `sheetfold reproduce {name}`) | | | | | | |")
            continue
        doc = json.loads(path.read_text())
        tag = "" if doc.get("preset") == "full" else f" ({doc.get('preset')} preset)"
        for r in doc.get("comparison", []):
            d = r.get("relative_difference")
            diff = (f"{100 * d:+.2f} %" if d is not None else f(r.get("difference")))
            res = {True: "PASS", False: "FAIL", None: ""}[r.get("pass")]
            cells = [f"{name}{tag}", r["quantity"], f(r["paper"]), f(r["ours"]), diff,
                     r.get("target", ""), res, r.get("note", "")]
            lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _case_numerics(doc: Any) -> list[dict[str, Any]]:
    """Every case record (method, spacing_lc, dt, ...) anywhere in a study JSON."""
    found = []
    if isinstance(doc, dict):
        if {"method", "spacing_lc", "dt", "id"} <= set(doc):
            found.append(doc)
        else:
            for v in doc.values():
                found += _case_numerics(v)
    elif isinstance(doc, list):
        for v in doc:
            found += _case_numerics(v)
    return found


def numerics_table(folder: Path | str = DEFAULT_OUT) -> str:
    """Per study and method: the cases the study ran itself, their particle spacings a0, time
    steps dt and contact stiffnesses, and the sum of their simulation wall times
    (``run_info.case_wall_seconds_by_method``: the compute time from scratch); the
    validation runs its own chains (its time: the study's wall time)."""
    lines = ["| study | method | cases | a0 / l_c | dt (s) | k_c / k_a | case wall time |",
             "|---|---|---|---|---|---|---|"]
    total, n_total = 0.0, 0
    for name in ORDER:
        path = Path(folder) / f"{name}.json"
        if not path.exists():
            continue
        doc = json.loads(path.read_text())
        ri = doc.get("run_info", {})
        recs = list({r["id"]: r for r in _case_numerics(doc)}.values())
        by = ri.get("case_wall_seconds_by_method")
        if name == "validation":
            total += ri.get("wall_seconds", 0.0)
            lines.append(f"| {name} | (own chains, rerun every time) | - | - | - | - | "
                         f"{ri.get('wall_seconds', 0):.0f} s |")
            continue
        if by is None:  # a JSON from before run_info had the case times
            by = {m: {"cases": None, "wall_seconds": None} for m in
                  sorted({r["method"] for r in recs})}
        if not by:
            src = ", ".join(doc.get("settings", {}).get("sources", [])) or "other studies"
            lines.append(f"| {name} | (none: reads the cases of {src}) | 0 | - | - | - | - |")
            continue
        for m, e in by.items():
            rs = [r for r in recs if r["method"] == m]
            a0 = sorted({round(r["spacing_lc"], 4) for r in rs if r.get("spacing_lc")})
            dts = [r["dt"] for r in rs if r.get("dt")]
            kc = sorted({r.get("contact_stiffness_factor") for r in rs
                         if r.get("contact_stiffness_factor") is not None})
            a0s = (", ".join(f"{v:g}" for v in a0) if len(a0) <= 4 else
                   f"{a0[0]:g} - {a0[-1]:g}") if a0 else "-"
            dt = (f"{min(dts):.3g}" if max(dts) == min(dts) else
                  f"{min(dts):.3g} - {max(dts):.3g}") if dts else "-"
            w = e.get("wall_seconds")
            if w is not None:
                total += w
                n_total += e["cases"]
            lines.append(f"| {name} | {m} | {'-' if e['cases'] is None else e['cases']} | {a0s} | "
                         f"{dt} | {', '.join(f'{v:g}' for v in kc) or '-'} | "
                         f"{'-' if w is None else _duration(w)} |")
    lines.append(f"| total | | {n_total} | | | | {_duration(total)} |")
    return "\n".join(lines) + "\n"


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds:.0f} s ({seconds / 60:.1f} min)"
    return f"{seconds:.0f} s ({seconds / 3600:.2f} h)"


def quasistatic_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The quasistatic study: w_f, h_f slopes by definition, and every variant's first fold."""
    path = Path(folder) / "quasistatic.json"
    if not path.exists():
        return ""
    doc = json.loads(path.read_text())
    pp, fi = doc["paper"], doc["fits"]
    lines = ["| quantity (slope against l_c) | curve 6 | curve 5 | curve 6 vs paper | "
             "curve 6 vs MK |", "|---|---|---|---|---|"]
    for key in ("width_centre_lc", "width_feed_lc", "width_loop_lc", "span_lc", "height_lc"):
        ref = ("fold_height_lc", "mk_fold_height_lc") if key == "height_lc" else \
            ("fold_width_lc", "mk_fold_width_lc")
        c6, c5 = (fi[f"{w}.{key}"]["proportional"] for w in ("curve6", "curve5"))
        lines.append(f"| {key} | {c6['slope']:.4g} +- {c6['slope_se']:.1g} | {c5['slope']:.4g} | "
                     f"{100 * rel(c6['slope'], pp[ref[0]]):+.1f} % | "
                     f"{100 * rel(c6['slope'], pp[ref[1]]):+.1f} % |")
    lines += ["", "| variant (E = 300 MPa) | method | dt (s) | w_f centre | loop width | h_f | "
              "closing footprint x | fed at closing | l_f |", "|---" * 9 + "|"]
    for name, v in doc.get("variants", {}).items():
        head = f"| {name} | {v.get('method')} | {v.get('dt') or 0:.3g} |"
        if not v.get("closed"):
            why = (f"{v.get('status')} at {v.get('fed_length_lc') or 0:.2f} l_c fed"
                   if v.get("status") != "completed" else
                   f"no closed fold in {v.get('fed_length_lc') or 0:.1f} l_c "
                   f"(widest spread {v.get('spread_max_lc') or 0:.2f})")
            lines.append(f"{head} {why} | | | | | |")
            continue
        c6 = v["curve6"]
        lines.append(f"{head} {c6['width_centre_lc']:.3f} | {c6['width_loop_lc']:.3f} | "
                     f"{c6['height_lc']:.4f} | {v['footprints_lc'][1]:+.2f} | "
                     f"{v['fed_at_close_lc']:.2f} | {v['fold_length_lc']:.1f} |")
    return "\n".join(lines) + "\n"


def convergence_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The convergence study: means +- standard errors over the same folds, and the relative
    change of each variant (in standard errors of the difference)."""
    path = Path(folder) / "convergence.json"
    if not path.exists():
        return ""
    doc = json.loads(path.read_text())
    var = ("base", "a0/2", "dt/2")
    lines = ["| case | quantity | base | a0/2 | change | dt/2 | change |",
             "|---|---|---|---|---|---|---|"]
    for name, c in doc.get("cases", {}).items():
        v, ch, nu = c["values"], c["changes"], c["numerics"]
        lines.append(f"| {name} | a0 / l_c; dt (s) | " + " | | ".join(
            f"{nu[k]['spacing_lc']:g}; {nu[k]['dt']:.3g}" for k in var) + " | |")
        lines.append(f"| {name} | folds averaged | " + " | | ".join(
            str(v[k]["n"]) for k in var) + " | |")
        for q, label in (("fold_length", "l_f / l_c"), ("fold_width", "w_f / l_c"),
                         ("fold_height", "h_f / l_c")):
            cells = []
            for k in var:
                cells.append(f"{v[k][q + '_lc']:.4g} +- {v[k][q + '_se_lc']:.2g}")
                if k != "base":
                    d, z = ch[k][q + "_lc"], ch[k]["in_standard_errors"][q + "_lc"]
                    cells.append("-" if d is None else f"{100 * d:+.2f} % ({z:+.1f} SE)")
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def cmd(args: argparse.Namespace) -> int:
    if args.list:
        for name, st in STUDIES.items():
            print(f"{name}: {st.title} ({st.figures})")
            for k, v in st.defaults.items():
                q = f"   [quick: {json.dumps(st.quick[k])}]" if k in st.quick else ""
                print(f"    {k} = {json.dumps(v)}{q}")
        return 0
    if args.table:
        print(comparison_table(args.out))
        print(numerics_table(args.out))
        for extra in (quasistatic_table, convergence_table):
            t = extra(args.out)
            if t:
                print(t)
        return 0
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
    overrides = _parse_set(args.set)
    if args.method:
        resolve_method(args.method)
        overrides.append((None, "method", args.method))
    known = {k for n in names for k in STUDIES[n].defaults}
    for target, key, _ in overrides:
        if target is None and key not in known:
            raise ParameterError("--set", key, "a setting of " + ", ".join(names)
                                 + " (sheetfold reproduce --list)")
    if args.dry_run:
        total = 0.0
        counted: set[str] = set()
        for n in names:
            d = dry_run(n, cache=args.cache, preset=args.preset, overrides=overrides,
                        out=args.out)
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
        return 0
    t0 = time.perf_counter()
    parts = ["--all"] if args.all else list(names)
    if args.preset != "full":
        parts += ["--preset", args.preset]
    if args.out != DEFAULT_OUT:
        parts += ["--out", str(args.out)]
    if args.cache != DEFAULT_CACHE:
        parts += ["--cache", str(args.cache)]
    parts += [f"--set {x}" for x in args.set]
    if args.method:
        parts += ["--method", args.method]
    command = "sheetfold reproduce " + " ".join(parts)
    for n in names:
        doc = run_study(n, out=args.out, cache=args.cache, preset=args.preset,
                        overrides=overrides, workers=args.workers, progress=not args.quiet,
                        command=command, figure=not args.no_figure)
        ri = doc["run_info"]
        print(f"{n}: wrote {Path(args.out) / (n + '.json')} in {ri['wall_seconds']:.1f} s "
              f"({ri['cases']} cases: {ri['cases_ran']} run, {ri['cases_skipped']} already done"
              f"{', ' + str(ri['cases_failed']) + ' failed' if ri['cases_failed'] else ''})")
    print(f"reproduce: {len(names)} stud{'y' if len(names) == 1 else 'ies'} in "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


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
                   "(default: implicit-verlet, the studies' method, else reference) or a name")
    p.add_argument("--workers", type=int, default=1, help="case processes (default 1)")
    p.add_argument("--dry-run", action="store_true",
                   help="list the cases, done or not, with estimated times; run nothing")
    p.add_argument("--list", action="store_true", help="the studies and their settings")
    p.add_argument("--table", action="store_true",
                   help="print the tables of REPRODUCTION.md from OUT/*.json (markdown): "
                   "paper vs ours, numerics and compute time, quasistatic, convergence")
    p.add_argument("--no-figure", action="store_true", help="write the JSON only")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd)
