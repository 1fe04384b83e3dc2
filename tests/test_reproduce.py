"""``sheetfold reproduce``: the fits on synthetic data with known coefficients, the fold
measurements the studies use on synthetic shapes with known l_f, w_f, h_f and morphology, the
bisection on a synthetic transition, and the study commands on tiny settings (JSON keys,
``--out`` isolation, resumability: a second run recomputes nothing)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sheetfold import cli
from sheetfold.analysis.folds import fold_geometry
from sheetfold.studies import fits, paper, reproduce as rp
from sheetfold.studies.cases import Case
from sheetfold.studies.common import STUDY_METHOD, resolve_method, sim_base
from sheetfold.studies.geometry import fit_geometry, height_measure_sensitivity
from sheetfold.studies.phase import phase_brackets
from sheetfold.studies.quasistatic import closing_touchdown, contact_line_at_feed
from sheetfold.studies.registry import STUDIES
from sheetfold.studies.study import Context, resolve_settings

ROOT = Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------- fits

def test_fit_line_and_proportional_recover_coefficients():
    x = np.linspace(1, 8, 9)
    f = fits.fit_line(x, 0.46 * x - 0.15)
    assert f["slope"] == pytest.approx(0.46, abs=1e-12)
    assert f["intercept"] == pytest.approx(-0.15, abs=1e-12)
    assert f["r2"] == pytest.approx(1.0)
    g = fits.fit_proportional(x, 3.35 * x)
    assert g["slope"] == pytest.approx(3.35, rel=1e-12)
    assert fits.fit_line([1.0], [2.0])["slope"] is None  # too few points: no invention
    assert fits.fit_line([1.0, np.nan, 3.0], [1.0, 5.0, 3.0])["slope"] == pytest.approx(1.0)


def test_fit_inertial_uses_only_inertial_points():
    phi = 4.2
    fr = np.array([0.1, 0.2, 0.5, 2.0, 3.0, 4.0])
    lf = np.where(fr < 1.0, 8.0, phi / fr)  # a gravitational plateau, then Eq. 13
    r = fits.fit_inertial(fr, lf, height_lc=9.0, ratio=10.0)
    assert r["regime_ok"]
    assert r["froude_used"] == [2.0, 3.0, 4.0]  # V0^2/(g l_f) = Fr^2 9 / l_f >= 10
    assert r["phi"] == pytest.approx(phi, rel=1e-12)
    assert r["scatter"] == pytest.approx(0.0, abs=1e-12)
    assert (r["froude_min"], r["froude_max"]) == (2.0, 4.0)
    # noisy data: phi is the geometric mean of Fr l_f
    noise = np.array([1.05, 0.95, 1.0])
    r2 = fits.fit_inertial(fr[3:], phi / fr[3:] * noise, ratio=10.0)
    assert r2["phi"] == pytest.approx(phi * np.prod(noise) ** (1 / 3), rel=1e-12)
    # no inertial point: the fastest ones, flagged
    r3 = fits.fit_inertial([0.1, 0.2, 0.3], [8.0, 8.0, 8.0], ratio=10.0)
    assert not r3["regime_ok"] and r3["froude_used"] == [0.2, 0.3]


def test_loglog_slope_of_a_power_law():
    fr = np.geomspace(0.1, 5, 10)
    lf = np.where(fr < 1, 8.0, 4.0 / fr ** 1.0)
    s = fits.loglog_slope(fr, lf, n_high=3)
    assert s["slope"] == pytest.approx(-1.0, abs=1e-12)
    assert len(s["froude_used"]) == 3 and max(s["froude_used"]) == pytest.approx(5.0)
    assert fits.loglog_slope(fr, 2.0 * fr ** -0.8, n_high=4)["slope"] == pytest.approx(-0.8)


def _synthetic_folds(lfc=4.65, m=0.23, n=0.05, p=0.46, q=-0.15, a=1.06):
    """Steady points with known Eq. 14 (below lfc), Eq. 15, plateau and contact law."""
    lf = np.concatenate([np.linspace(1.5, 4.2, 6), np.linspace(5.3, 9.0, 6)])
    plateau = m * lfc + n
    pts = []
    for x in lf:
        line = x > lfc
        pts.append({"fold_length_lc": float(x), "fold_width_lc": p * x + q,
                    "fold_height_lc": plateau if line else m * x + n,
                    "contact_length_lc": a * (x - lfc) if line else 0.1,
                    "morphology": "line" if line else "point"})
    return pts, plateau


def test_fit_geometry_recovers_m_n_p_q_and_critical_length():
    pts, plateau = _synthetic_folds()
    g = fit_geometry(pts, pts)
    assert g["m"] == pytest.approx(0.23, abs=1e-12)
    assert g["n"] == pytest.approx(0.05, abs=1e-12)
    assert g["p"] == pytest.approx(0.46, abs=1e-12)
    assert g["q"] == pytest.approx(-0.15, abs=1e-12)
    assert g["height_plateau_lc"] == pytest.approx(plateau)
    assert g["critical_fold_length_lc"] == pytest.approx(4.65, abs=1e-9)
    crit = g["critical"]["steady_points"]
    assert crit["contact_extrapolation"] == pytest.approx(4.65, abs=1e-9)
    assert crit["height_intersection"] == pytest.approx(4.65, abs=1e-9)
    assert 4.2 < crit["class_boundary"] < 5.3 and not crit["classes_overlap"]


def test_eq14_by_height_measure_recovers_each_line():
    """The h_f-window sensitivity refits Eq. 14 with h_f read three ways: on points whose
    three heights lie on three known lines (close < window < max, as a point-contact fold
    that keeps rising), each fit gives back its line to round-off, over the point-contact
    runs that have all three (a line-contact run and one without the measures are left
    out)."""
    lines = {"close": (0.20, 0.04), "window": (0.23, 0.05), "max": (0.25, 0.07)}
    pts = [{"fold_length_lc": lf, "morphology": "point",
            "fold_height_by_measure_lc": {k: m * lf + n for k, (m, n) in lines.items()}}
           for lf in (1.0, 1.8, 2.5, 3.3, 4.1)]
    pts.append({"fold_length_lc": 8.0, "morphology": "line",
                "fold_height_by_measure_lc": {k: 0.9 for k in lines}})
    pts.append({"fold_length_lc": 2.0, "morphology": "point", "fold_height_by_measure_lc": None})
    sens = height_measure_sensitivity(pts)
    assert (sens["n_runs"], sens["n_point_runs"]) == (5, 6)
    for k, (m, n) in lines.items():
        assert sens[k]["m"] == pytest.approx(m, abs=1e-12)
        assert sens[k]["n"] == pytest.approx(n, abs=1e-12)


def test_self_contact_curve6_is_the_upper_layer_reaching_the_ground():
    """With self-contact the quasistatic fold's curve 6 is the first frame from the closing
    on where sheet fed after the closing particle lies on the ground itself (below half the
    contact distance D), not on the lower layer (at D); the closing is read from the pile's
    touchdowns, which the kernel's ground log does not have."""
    D = 1e-4
    lower = np.column_stack([np.linspace(0.0, -0.1, 11), np.zeros(11)])

    def frame(upper_y):
        upper = np.column_stack([np.linspace(-0.05, 0.01, len(upper_y)), upper_y])
        return (0.0, np.vstack([lower, upper]))
    frames = [frame([D, D, 0.02]), frame([D, D, D]), frame([D, D, 0.3 * D]), frame([D, 0.0, 0.0])]
    assert contact_line_at_feed(frames, 0, 10, D) == 2
    assert contact_line_at_feed(frames[:2], 0, 10, D) is None
    summ = {"folds": {"touchdown_times": [], "touchdown_particles": [],
                      "pile": {"touchdown_times": [1.5], "touchdown_particles": [10]}}}
    assert closing_touchdown(summ) == (1.5, 10)
    del summ["folds"]["pile"]
    assert closing_touchdown(summ) == (math.inf, None)


def test_quasistatic_fold_with_self_contact_closes_as_on_the_ground(tmp_path):
    """The paper's curves 5-6 with the layers touching (issue #11): the quick preset's slow
    damped fold, once with the ground as the lower layer (zero thickness, the paper's and
    Mahadevan-Keller's picture) and once with self-contact and friction between the layers
    equal to the ground's.

    With self-contact the descending sheet closes the fold on the lower layer (the pile's
    touchdown, none on the ground), so at the closing (curve 5) the loop is the
    zero-thickness loop met one thickness h higher: the closing touchdown is resolved to a
    particle and the layer can be met one particle sooner (at the full preset it is: l_f
    7.0 against 7.1 l_c), so l_f within a0 and w_f, h_f within a0 / 2 + 2 h (the footprint
    midpoint moves by half the closing footprint's move; measured here: the same particle,
    0.0005 and 0.0014 l_c; h / l_c = 0.0025, a0 = 0.13 l_c). The upper layer then lies
    down on the lower one back to the free end at the feed plane and reaches the ground past
    it (curve 6, before the run ends), the layers never closer than h / 2."""
    out, cache = tmp_path / "out", tmp_path / "cache"
    variants = ('quasistatic.variants={"zero thickness" = {}, "self-contact" = '
                '{"sheet.self_contact" = true, "sheet.self_friction" = 1.0}}')
    assert cli.main(["reproduce", "quasistatic", "--preset", "quick", "--out", str(out),
                     "--cache", str(cache), "--quiet", "--no-figure", "--set", variants]) == 0
    v = json.loads((out / "quasistatic.json").read_text())["variants"]
    flat, layered = v["zero thickness"], v["self-contact"]
    assert flat["closed"] and layered["closed"] and "contact_line_at_feed" not in flat
    thickness_lc, a0_lc = 1e-4 / layered["l_c"], layered["spacing_lc"]
    assert layered["fold_length_lc"] == pytest.approx(flat["fold_length_lc"], abs=1.01 * a0_lc)
    for key in ("width_centre_lc", "height_lc"):
        assert layered["curve5"][key] == pytest.approx(
            flat["curve5"][key], abs=0.5 * a0_lc + 2 * thickness_lc), key
    assert layered["contact_line_at_feed"] is True
    fed = {c: e["fed_length_lc"] for c, e in layered["events"].items()}
    assert fed["5"] < fed["6"] < layered["fed_length_lc"] - 0.1
    stats = json.loads((cache / "cases" / layered["id"] / "summary.json").read_text())["stats"]
    assert stats["self_crossings"] == 0 and stats["min_self_gap"] > 0.5e-4


def test_critical_length_with_overlapping_classes():
    lf = [3.0, 4.0, 4.8, 4.6, 5.5, 6.0]
    morph = ["point", "point", "point", "line", "line", "line"]
    c = [0.1, 0.1, 0.2, 0.6, 0.9, 1.4]
    r = fits.critical_fold_length(lf, c, morph)
    assert r["classes_overlap"] is True
    assert r["misclassified"] == 1
    assert 4.0 < r["class_boundary"] < 5.5


def test_crossing_and_eq16():
    phi = 3.1
    fr = np.geomspace(0.3, 4, 9)
    lf = phi / fr
    vc = fits.crossing(fr, lf, paper.CRITICAL_FOLD_LENGTH_LC)
    assert vc == pytest.approx(paper.eq16(phi), rel=1e-12)
    assert fits.crossing(fr, lf, 100.0) is None


def test_interp_phi():
    table = [(0.0, 5.0), (2.0, 4.0), (4.0, 3.0)]
    assert fits.interp_phi(1.0, table) == (pytest.approx(4.5), True)
    assert fits.interp_phi(9.0, table) == (pytest.approx(3.0), False)


# ----------------------------------------------------------------------------- synthetic shapes

def _resample(path: np.ndarray, a0: float) -> np.ndarray:
    d = np.r_[0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    s = np.arange(0, d[-1] + 1e-12, a0)
    return np.column_stack([np.interp(s, d, path[:, 0]), np.interp(s, d, path[:, 1])])


def _loop_fold(flat=3.5, radius=0.45, close_x=-1.6, rise=0.0, n=4000):
    """A quasistatic-like closed fold (units of l_c): from the tip at x = 0 along the ground
    to x = -flat, a circular end of the given radius (far end at x = -flat - radius, top at
    2 radius), back along the top, and down to the ground at close_x."""
    lower = np.column_stack([np.linspace(0, -flat, n), np.zeros(n)])
    th = np.linspace(-np.pi / 2, -3 * np.pi / 2, n)
    arc = np.column_stack([-flat + radius * np.cos(th), radius + radius * np.sin(th)]) \
        + [0, rise]
    top = np.column_stack([np.linspace(-flat, close_x, n), np.full(n, 2 * radius + rise)])
    down = np.column_stack([np.full(n, close_x), np.linspace(2 * radius + rise, 0, n)])
    return np.vstack([lower, arc, top, down])


def test_fold_measures_of_the_studies_on_a_synthetic_line_fold():
    l_c, a0 = 1.0, 0.01
    pos = _resample(_loop_fold(), a0)
    last = len(pos) - 1
    g = fold_geometry(pos, 0, last, a0, l_c, footprints=(0.0, -1.6))
    length = 3.5 + math.pi * 0.45 + (3.5 - 1.6) + 0.9
    assert g["fold_length_lc"] == pytest.approx(length, abs=2 * a0)
    assert g["fold_height_lc"] == pytest.approx(0.9, abs=1e-3)
    assert g["width_from_feed_lc"] == pytest.approx(3.95, abs=1e-3)  # far end to x = 0
    assert g["fold_width_lc"] == pytest.approx(3.95 - 0.8, abs=1e-3)  # to the centre line
    assert g["loop_width_lc"] == pytest.approx(3.95 - 1.6, abs=1e-3)  # to the closing footprint
    # the flat part plus the arc's bit below the contact height y_c = 0.01 l_c
    assert g["contact_length_lc"] == pytest.approx(3.5 + math.sqrt(2 * 0.45 * 0.01), abs=2 * a0)
    assert g["morphology"] == "line" and g["side"] == -1


def test_fold_measures_on_a_synthetic_point_fold():
    # a loop touching the ground at one point: a circle of radius 0.5 standing on the ground
    l_c, a0 = 1.0, 0.01
    th = np.linspace(-np.pi / 2, 3 * np.pi / 2, 5000)
    path = np.column_stack([0.5 * np.cos(th) + 1.0, 0.5 + 0.5 * np.sin(th)])
    pos = _resample(path, a0)
    g = fold_geometry(pos, 0, len(pos) - 1, a0, l_c, footprints=(1.0, 1.0))
    assert g["fold_length_lc"] == pytest.approx(math.pi, abs=2 * a0)
    assert g["fold_height_lc"] == pytest.approx(1.0, abs=1e-3)
    assert g["fold_width_lc"] == pytest.approx(0.5, abs=1e-3)
    assert g["morphology"] == "point" and g["contact_length_lc"] < 0.5


# ----------------------------------------------------------------------------- bisection

class _FakeContext(Context):
    """Runs no simulation: a case is point contact iff Fr > vc(mu)."""

    def __init__(self, vc, **kw):
        study = STUDIES["phase-diagram"]
        super().__init__(study, resolve_settings(study, "full", kw.pop("overrides", [])),
                         Path("/nonexistent"), Path("/nonexistent"), progress=False, **kw)
        self.vc = vc
        self.ran = []

    def run_cases(self, part, base, assigns):
        out = []
        for a in assigns:
            fr, mu = a["feed.froude"], a["sheet.viscosity_ratio"]
            self.ran.append((mu, fr))
            c = Case({"id": f"{mu}-{fr}", "status": "completed"}, Path("/nonexistent"), a)
            c.__dict__["summary"] = {"steady": {"morphology": "point" if fr > self.vc(mu)
                                                else "line", "fold_length_lc": 1.0}}
            out.append(c)
        return out


def test_bisection_brackets_a_synthetic_transition():
    vc = lambda mu: 1.3 - 0.1 * mu  # noqa: E731
    ctx = _FakeContext(vc, overrides=[(None, "seed_from_speed_sweep", False),
                                      (None, "viscosity_ratios", [0.0, 2.0]),
                                      (None, "rtol", 0.02), (None, "max_rounds", 20)])
    groups = phase_brackets(ctx)
    for mu, g in groups.items():
        assert g["status"] == "converged"
        assert g["lo"] < vc(mu) <= g["hi"]
        assert g["hi"] / g["lo"] - 1 <= 0.02
        assert math.sqrt(g["lo"] * g["hi"]) == pytest.approx(vc(mu), rel=0.02)
    # rounds: log2(ln(4.5/0.28) / ln(1.02)) = 7.1 -> 8, plus the two ends, per viscosity
    assert len(ctx.ran) == 2 * (2 + 8)


def test_bisection_reports_no_transition():
    ctx = _FakeContext(lambda mu: 100.0, overrides=[(None, "seed_from_speed_sweep", False),
                                                    (None, "viscosity_ratios", [1.0])])
    g = phase_brackets(ctx)[1.0]
    assert g["status"] == "no_transition" and "line at both" in g["message"]


# ----------------------------------------------------------------------------- settings

def test_settings_presets_and_overrides():
    st = STUDIES["dynamic"]
    s = resolve_settings(st, "full", [])
    assert s == st.defaults
    q = resolve_settings(st, "quick", [(None, "froude", 0.9), ("speed-sweep", "froudes", [1])])
    assert q["froude"] == 0.9 and q["spacing_lc"] == st.quick["spacing_lc"]
    with pytest.raises(Exception, match="a setting of dynamic"):
        resolve_settings(st, "full", [("dynamic", "nope", 1)])
    assert rp.parse_set(["speed-sweep.froudes=[0.5, 1.0]", "method=\"fast\""]) == [
        ("speed-sweep", "froudes", [0.5, 1.0]), (None, "method", "fast")]


def test_method_resolution():
    from sheetfold.integrators import METHODS

    # the studies' integrator, not whatever "fast" names: the committed results stay valid
    assert resolve_method("auto") == STUDY_METHOD == "implicit-verlet"
    assert METHODS[STUDY_METHOD].name == "implicit-verlet"
    assert resolve_method("reference") == "reference"
    with pytest.raises(Exception, match="method"):
        resolve_method("no-such-method")


def test_unknown_study_and_setting_exit_2(capsys):
    assert cli.main(["reproduce", "no-such-study"]) == 2
    assert cli.main(["reproduce", "dynamic", "--set", "bogus=1"]) == 2
    assert "bogus" in capsys.readouterr().err


def test_estimate_matches_the_cost_model():
    run = sim_base({"froude": 0.5, "fed_length_lc": 10.0, "frames": 10,
                       "method": "reference"})
    est = rp.estimate_seconds(run, ns=10.0)
    from sheetfold import config
    from sheetfold.feeding import duration_for_fed_length

    p = config.from_dict(run)
    steps = duration_for_fed_length(p, p.run.fed_length) / p.dt
    n0 = p.feed.height / p.numerics.spacing + 1
    assert est == pytest.approx(steps * (n0 + 5 / p.derived.spacing_lc) * 1e-8, rel=1e-9)


# ----------------------------------------------------------------------------- the commands

QUICK = ["dynamic", "speed-sweep", "phase-diagram", "geometry"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("reproduce")
    # one case cache for the session: test_predict.py's quick fits run the same cases
    out, cache = base / "out", tmp_path_factory.getbasetemp() / "reproduce-quick-cache"
    rc = cli.main(["reproduce", *QUICK, "--preset", "quick", "--out", str(out), "--cache",
                   str(cache), "--quiet", "--set", "dynamic.check_reference=false"])
    assert rc == 0
    return out, cache


def test_quick_studies_write_their_keys(quick_run):
    out, _ = quick_run
    d = json.loads((out / "dynamic.json").read_text())
    for k in ("fold_length_lc", "fold_width_lc", "fold_height_lc", "morphology", "settings",
              "method", "comparison", "run_info"):
        assert k in d
    assert d["preset"] == "quick" and d["settings"]["spacing_lc"] == 0.13
    assert d["case"]["spacing_lc"] == pytest.approx(0.13, rel=0.01) and d["case"]["dt"] > 0
    s = json.loads((out / "speed-sweep.json").read_text())
    assert [r["viscosity_ratio"] for r in s["phi"]] == [0.0, 2.0]
    assert all(r["phi"] is not None and r["phi"] > 0 for r in s["phi"])
    assert "slope" in s and all(len(c["points"]) == 4 for c in s["curves"])
    g = json.loads((out / "geometry.json").read_text())
    for k in ("m", "n", "p", "q", "critical_fold_length_lc"):
        assert k in g
    assert g["p"] is not None and g["p"] > 0
    ph = json.loads((out / "phase-diagram.json").read_text())
    for r in ph["rows"]:
        for k in ("viscosity_ratio", "critical_froude_sim", "critical_froude_eq16"):
            assert k in r
    for name in QUICK:
        assert (out / f"{name}.png").stat().st_size > 10_000


def test_out_leaves_the_committed_results_alone(quick_run):
    results = ROOT / "results"
    before = {p.name: p.stat().st_mtime_ns for p in results.glob("*")} if results.exists() else {}
    out, cache = quick_run
    assert cli.main(["reproduce", "dynamic", "--preset", "quick", "--out", str(out), "--cache",
                     str(cache), "--quiet", "--no-figure",
                     "--set", "dynamic.check_reference=false"]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in results.glob("*")} if results.exists() else {}
    assert before == after


def test_second_run_recomputes_nothing(quick_run, tmp_path):
    out, cache = quick_run
    again = tmp_path / "again"
    assert cli.main(["reproduce", *QUICK, "--preset", "quick", "--out", str(again), "--cache",
                     str(cache), "--quiet", "--no-figure",
                     "--set", "dynamic.check_reference=false"]) == 0
    for name in QUICK:
        first = json.loads((out / f"{name}.json").read_text())
        second = json.loads((again / f"{name}.json").read_text())
        ri = second["run_info"]
        assert ri["cases_ran"] == 0 and ri["cases_skipped"] == ri["cases"] > 0, name
        # the compute time of the study's own cases is that of the first run's cases
        assert ri["case_wall_seconds"] == first["run_info"]["case_wall_seconds"], name
        assert ri["own_cases"] == sum(e["cases"] for e in
                                      ri["case_wall_seconds_by_method"].values()), name
        assert (ri["case_wall_seconds"] > 0) == (name != "geometry"), name
        # the same numbers from the same cases
        for k in ("fold_length_lc", "phi", "m", "p", "rows"):
            if k in first:
                assert json.dumps(first[k]) == json.dumps(second[k]), (name, k)


def test_dry_run_lists_done_cases(quick_run, capsys):
    _, cache = quick_run
    assert cli.main(["reproduce", "speed-sweep", "--preset", "quick", "--cache", str(cache),
                     "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert text.count("done ") == 8 and "todo" not in text


def test_table_markdown(quick_run, capsys):
    out, _ = quick_run
    assert cli.main(["reproduce", "--table", "--out", str(out)]) == 0
    t = capsys.readouterr().out
    assert t.startswith("| study | quantity | paper | ours |")
    assert "p (Eq. 15, w_f slope)" in t and "(not run: `sheetfold reproduce validation`)" in t
    assert "| study | method | cases | a0 / l_c |" in t and "\n| total | |" in t


def _finished(cache: Path) -> dict[str, int]:
    """Finished case id -> mtime of its summary.json (rewritten if the case ran again)."""
    from sheetfold.sweep.cases import is_finished, read_record

    return {d.name: (d / "summary.json").stat().st_mtime_ns
            for d in sorted((cache / "cases").glob("*")) if is_finished(read_record(d))}


@pytest.mark.parametrize("signum", ["SIGKILL", "SIGTERM"])
def test_killed_driver_restarted_recomputes_no_finished_case(tmp_path, signum):
    """Issue #15: ``reproduce`` killed (SIGKILL, no clean-up; or SIGTERM, handled like
    Ctrl-C: exit 143) once some cases are finished, run again, recomputes none of them and
    completes the rest."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cache, out = tmp_path / "cache", tmp_path / "out"
    args = ["reproduce", "speed-sweep", "--preset", "quick", "--out", str(out), "--cache",
            str(cache), "--quiet", "--no-figure", "--set", "speed-sweep.viscosity_ratios=[0.0]"]
    main = "import sys; from sheetfold.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", main, *args],
                            start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while not _finished(cache) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            if signum == "SIGKILL":
                os.killpg(proc.pid, signal.SIGKILL)
            else:  # the driver alone, as `kill PID` does: it stops its cases itself
                os.kill(proc.pid, signal.SIGTERM)
        err = proc.communicate(timeout=120)[1].decode()
    if signum == "SIGTERM" and proc.returncode != 0:  # (0: it had finished first)
        assert proc.returncode == 143, err
        assert "interrupted" in err and "Traceback" not in err, err
    before = _finished(cache)
    assert before, "no case finished before the kill"
    assert cli.main(args) == 0
    ri = json.loads((out / "speed-sweep.json").read_text())["run_info"]
    after = _finished(cache)
    assert ri["cases"] == len(after) == 4
    assert {k: after[k] for k in before} == before  # the finished ones were not run again
    assert ri["cases_skipped"] == len(before) and ri["cases_ran"] == 4 - len(before)


def test_results_of_other_settings_are_not_overwritten(tmp_path, capsys):
    """Issue #15, never lose a result: ``--out`` holding a study's result made with other
    settings is refused before any work (exit 2, naming the folder and --force); the same
    settings again go on (a dry run writes nothing and is never refused)."""
    from sheetfold.studies import reproduce as rp
    from sheetfold.studies.registry import ORDER, STUDIES
    from sheetfold.studies.study import resolve_settings

    out = tmp_path / "out"
    out.mkdir()
    quick = json.loads(json.dumps(resolve_settings(STUDIES["speed-sweep"], "quick", [])))
    (out / "speed-sweep.json").write_text(json.dumps({"settings": quick}))
    base = ["reproduce", "speed-sweep", "--out", str(out), "--cache", str(tmp_path / "cache"),
            "--quiet"]
    assert cli.main(base) == 2  # the full preset over the quick one's result, before work
    err = capsys.readouterr().err
    assert str(out) in err and "--force" in err
    assert not (tmp_path / "cache").exists()
    assert cli.main(base + ["--dry-run"]) == 0
    rp._refuse_other_results(out, ["speed-sweep"], "quick", [])  # the same settings: on
    # the committed results are what the default command makes: not refused
    rp._refuse_other_results(ROOT / "results", list(ORDER), "full", [])
