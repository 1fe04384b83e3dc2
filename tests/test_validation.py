"""Appendix B (clamped elastica) and Appendix C (damped beam) validations.

The default suite runs reduced sizes (about 20 s together); the full-size runs of the
committed figures are marked slow (``pytest -m slow``).  Every check compares with physics
(analytic limits, the continuum theory, the discrete chain's exact mode) at a stated
tolerance.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sheetfold import ParameterError, Sheet
from sheetfold.cli import main
from sheetfold.validation import damped_beam as db
from sheetfold.validation import elastica as el

# a film with L0 = 40 h (the paper's); only L0/h matters for the equilibrium
FILM = Sheet(youngs_modulus=4e9, thickness=0.025, density=500.0, width=0.1)


# --------------------------------------------------------------------------------------
# shooting solver vs analytic limits
# --------------------------------------------------------------------------------------

def test_critical_strain_is_euler_strain():
    # clamped-clamped Euler load 4 pi^2 EI / L^2: strain 4 pi^2 I / (A L^2) = pi^2 / 4800 at
    # L0 = 40 h; the extensible correction (1 - beta f) f = 4 pi^2 is O(beta f) = 0.2 %
    euler = 4 * math.pi**2 / (12 * 40.0**2)
    eps = el.critical_end_shortening(40.0)
    assert eps == pytest.approx(euler, rel=3e-3)
    f = el.critical_force(40.0)
    assert (1 - el.beta(40.0) * f) * f == pytest.approx(4 * math.pi**2, rel=1e-12)


def test_onset_small_deflection():
    # just past onset zeta/L0 = (2/pi) sqrt(Delta L/L0 - eps_c), from y = (zeta/2)(1 - cos 2 pi s/L)
    # whose inextensible shortening is pi^2 zeta^2 / (4 L); the corrections are O(eps_c) ~ 5e-4
    # and O(zeta^2/L^2).  A 1 % error in eps_c would be a 50 % error at the first point.
    eps = el.critical_end_shortening(40.0)
    loads = [eps * 1.01, eps * 1.03, eps * 1.1]
    z = el.solve_branch(40.0, loads).deflection
    ratio = z / el.small_deflection(loads, 40.0)
    assert np.all(np.abs(ratio - 1) < 1e-3)
    assert ratio[0] == pytest.approx(ratio[1], abs=3e-5)  # sqrt law at onset


def test_inextensible_limit_matches_elliptic_solution():
    # L0/h = 1e5: extensibility ~ 1e-10; exact clamped elastica Delta L/L0 = 2 (1 - E/K),
    # zeta/L0 = p / K, and its self-contact from incomplete elliptic integrals
    br = el.solve_branch(1e5)
    errs = []
    for pt in br.points[5::10]:
        p = brentq(lambda p: el.inextensible(p)[0] - pt.end_shortening, 1e-9, 1 - 1e-12)
        errs.append(pt.deflection / el.inextensible(p)[1] - 1)
    assert np.max(np.abs(errs)) < 1e-6
    d_c, z_c = el.inextensible_contact()
    assert br.contact.end_shortening == pytest.approx(d_c, abs=1e-7)
    assert br.contact.deflection == pytest.approx(z_c, rel=1e-6)
    assert 0.84 < d_c < 0.86


def test_paper_film_contact_and_shape():
    br = el.solve_branch(40.0)
    c = br.contact
    # extensible film: contact slightly later than the inextensible 0.84865
    assert 0.8487 < c.end_shortening < 0.8495
    assert abs(c.neck_gap) < 1e-9
    xy = el.shape(c, 40.0)
    # clamped ends, the far end at L0 - Delta L, symmetric
    assert xy[0] == pytest.approx([0, 0], abs=1e-12)
    assert xy[-1] == pytest.approx([1 - c.end_shortening, 0], abs=1e-9)
    assert np.max(xy[:, 1]) == pytest.approx(c.deflection, rel=1e-9)
    # the branch rises monotonically from onset to about Delta L/L0 = 0.8, then turns down
    z = br.deflection_h
    assert z[0] > 0 and np.argmax(z) > 0.8 * len(z)


def test_shooting_rejects_bad_input():
    with pytest.raises(ParameterError):
        el.solve_branch(-1.0)
    with pytest.raises(ParameterError):
        el.solve_branch(40.0, [0.001])  # below the critical strain


# --------------------------------------------------------------------------------------
# particle film vs shooting
# --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def particle_films():
    loads = [0.05, 0.3, 0.7]
    sims = {n: el.simulate_branch(FILM, 1.0, n, loads) for n in (41, 81)}
    theory = el.solve_branch(40.0, loads).deflection_h
    return loads, sims, theory


def test_particle_film_relaxes_symmetric(particle_films):
    loads, sims, _ = particle_films
    for n, pts in sims.items():
        for p in pts:
            assert p.relaxed and p.energy_ratio < 1e-10
            assert p.deflection > 0  # buckled the way the imperfection says
            # clamped ends held, mirror symmetric
            assert p.positions[[0, 1, -2, -1], 1] == pytest.approx(0, abs=1e-15)
            assert p.positions[-1, 0] == pytest.approx(1 - p.end_shortening, abs=1e-12)
            mirror = p.positions[::-1] * [-1, 1] + [1 - p.end_shortening, 0]
            assert np.max(np.abs(p.positions - mirror)) < 1e-6


def test_particle_film_matches_shooting(particle_films):
    # The particle clamp fixes the direction of the end segment, whose mid-point is a0/2
    # inside: the bent length is L0 - a0.  Against the shooting solution of that length
    # the film agrees to 0.1 %; against L0 the error is first order, -(0.5..1) a0/L0, and
    # the Richardson extrapolation of N = 41 and 81 removes it to 0.1 %.
    loads, sims, theory = particle_films
    z = {}
    for n, pts in sims.items():
        z[n] = np.array([p.deflection for p in pts])
        eff = el.effective_length_theory(40.0, n, loads)
        assert np.max(np.abs(z[n] / eff - 1)) < 1e-3
        err = z[n] / theory - 1
        a0 = 1.0 / (n - 1)
        assert np.all(err < 0) and np.all(err > -1.2 * a0)
    richardson = 2 * z[81] - z[41]
    assert np.max(np.abs(richardson / theory - 1)) < 1e-3


def test_relaxation_does_not_change_the_equilibrium():
    # the damping (per step or as a rate) only sets how fast equilibrium is reached
    a = el.simulate_branch(FILM, 1.0, 41, [0.2], el.Relaxation())[0]
    b = el.simulate_branch(FILM, 1.0, 41, [0.2], el.Relaxation(critical_multiple=2.0))[0]
    assert a.deflection == pytest.approx(b.deflection, abs=1e-5)


def test_particle_film_rejects_bad_input():
    with pytest.raises(ParameterError):
        el.simulate_branch(FILM, 1.0, 40, [0.1])  # even: no middle particle
    with pytest.raises(ParameterError):
        el.simulate_branch(FILM, 1.0, 41, [0.3, 0.1])  # not increasing


# --------------------------------------------------------------------------------------
# damped beam
# --------------------------------------------------------------------------------------

def test_theory_reproduces_paper_theory_column():
    b = db.Beam()
    assert db.theory(b, 0).frequency_damped == pytest.approx(128.25, abs=0.01)
    for nu, (f_th, z_th, _, _) in db.PAPER_TABLE_II.items():
        t = db.theory(b, nu)
        # one decimal, rounded, except nu = 10 where 128.255 is printed as 128.2 (truncated)
        assert f_th in (round(t.frequency_damped, 1), math.floor(10 * t.frequency_damped) / 10)
        assert t.damping_ratio == pytest.approx(z_th, abs=0.00006)


def test_peak_analysis_on_exact_damped_cosine():
    # Eq. C1 and parabolic peak refinement on a sampled exact response, 200 frames/period
    zeta, f1 = 0.2, 100.0
    wn, wd = 2 * math.pi * f1, 2 * math.pi * f1 * math.sqrt(1 - zeta**2)
    t = np.arange(0, 3.3 / (wd / (2 * math.pi)), 1 / (200 * wd / (2 * math.pi)))
    y = np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    tp, ap = db.find_peaks(t, y)
    assert len(tp) == 3
    assert np.mean(1 / np.diff(tp)) == pytest.approx(wd / (2 * math.pi), rel=1e-6)
    assert np.mean(db.damping_ratio_from_peaks(ap)) == pytest.approx(zeta, rel=1e-5)


@pytest.mark.parametrize("nu,n", [(0.0, 21), (4000.0, 21), (2000.0, 31)])
def test_damped_beam_small(nu, n):
    # Tolerances: against the continuum theory 0.5 % (the paper's Table II level); the
    # chain's own first mode is lower by S = (sin x/x)^2, x = pi/(2(N-1)), an
    # O((pi/N)^2) discretisation error of 0.21 % at N = 21 and 0.09 % at N = 31.
    # Against that exact discrete mode the simulation must agree to 1e-4 (what is left is
    # peak interpolation, time stepping and the 1e-4 L amplitude's nonlinearity).
    b = db.Beam()
    run = db.run_beam(b, nu, n)
    th, ch = db.theory(b, nu), db.chain_theory(b, nu, n)
    assert run.frequency == pytest.approx(th.frequency_damped, rel=0.005)
    assert run.frequency == pytest.approx(ch.frequency_damped, rel=1e-4)
    if nu == 0:
        assert abs(run.damping_ratio) < 1e-6
    else:
        assert run.damping_ratio == pytest.approx(th.damping_ratio, rel=0.005)
        assert run.damping_ratio == pytest.approx(ch.damping_ratio, rel=1e-4)
    assert 1 - db.chain_factor(n) == pytest.approx((math.pi / (2 * (n - 1)))**2 / 3, rel=0.01)
    r = db.row(b, run)
    assert r["pass"] is True


def test_damped_beam_rejects_bad_input():
    with pytest.raises(ParameterError):
        db.Beam(youngs_modulus=0.0)
    with pytest.raises(ParameterError):
        db.run_beam(db.Beam(), -1.0, 21)
    with pytest.raises(ParameterError):
        db.run_beam(db.Beam(), 0.0, 20)
    with pytest.raises(ParameterError):
        db.run_beam(db.Beam(), 30000.0, 21)  # zeta_1 > 1: over-damped


# --------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------

def test_cli_damped_beam_json(tmp_path, capsys):
    fig = tmp_path / "beam.png"
    rc = main(["validate", "damped-beam", "--particles", "21", "--viscosity", "0,2000",
               "--viscosity", "10", "--convergence", "21", "--json", "--figure", str(fig)])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["viscosity"] for r in out["rows"]] == [0, 2000, 10]
    for r in out["rows"] + out["convergence"]:
        for key in ("viscosity", "frequency_theory_hz", "frequency_sim_hz",
                    "damping_ratio_theory", "damping_ratio_sim", "pass"):
            assert key in r
        assert r["pass"] is True
    assert fig.stat().st_size > 10_000


def test_cli_elastica_json(tmp_path, capsys):
    fig = tmp_path / "el.png"
    rc = main(["validate", "elastica", "--particles", "41", "--end-shortening", "0.1,0.5",
               "--json", "--figure", str(fig)])
    assert rc == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert [r["end_shortening"] for r in out["rows"]] == [0.1, 0.5]
    for r in out["rows"]:
        assert {"end_shortening", "deflection_theory", "deflection_sim", "pass"} <= set(r)
        assert r["pass"] is False  # N = 41: the O(a0/L0) clamp error is 1.4-1.9 %
    assert "FAIL" in cap.err
    assert out["contact"]["end_shortening"] == pytest.approx(0.8489, abs=1e-4)
    assert fig.stat().st_size > 10_000


# one cheap Table II row: the figure's location is under test, not the physics
QUICK_BEAM = ["validate", "damped-beam", "--particles", "21", "--viscosity", "10",
              "--convergence", "none"]


def test_cli_figure_goes_under_runs_by_default(tmp_path, monkeypatch):
    # run from anywhere (a clone's root included), the default must not write docs/...
    monkeypatch.chdir(tmp_path)
    assert main(QUICK_BEAM) == 0
    assert (tmp_path / "runs" / "validation" / "damped_beam.png").stat().st_size > 10_000
    assert not (tmp_path / "docs").exists()


def test_cli_figure_goes_into_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(QUICK_BEAM + ["--out", str(tmp_path / "figs")]) == 0
    assert (tmp_path / "figs" / "damped_beam.png").stat().st_size > 10_000
    assert not (tmp_path / "runs").exists()


def test_cli_out_naming_a_file_exits_2(tmp_path, capsys):
    path = tmp_path / "taken"
    path.write_text("not a folder")
    # refused before anything is simulated, so the full-size defaults cost nothing
    assert main(["validate", "elastica", "--out", str(path)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(path) in err
    assert path.read_text() == "not a folder"


@pytest.mark.parametrize("argv,flag", [
    (["validate", "damped-beam", "--youngs-modulus=-4e9"], "--youngs-modulus"),
    (["validate", "damped-beam", "--viscosity", "abc"], "--viscosity"),
    (["validate", "damped-beam", "--viscosity=-5"], "--viscosity"),
    (["validate", "damped-beam", "--convergence", "20"], "--convergence"),
    (["validate", "damped-beam", "--density", "0"], "--density"),
    (["validate", "elastica", "--thickness", "0"], "--thickness"),
    (["validate", "elastica", "--particles", "40"], "--particles"),
    (["validate", "elastica", "--end-shortening", "0.95"], "end-shortening"),
])
def test_cli_bad_options_exit_2(argv, flag, capsys):
    assert main(argv + ["--no-figure"]) == 2
    err = capsys.readouterr().err
    assert flag in err and "must be" in err


# --------------------------------------------------------------------------------------
# full size (the committed figures); pytest -m slow
# --------------------------------------------------------------------------------------

@pytest.mark.slow
def test_full_elastica_fig11():
    result, _ = el.validate(FILM, 1.0, el.PAPER_PARTICLES)
    assert result["pass"] and result["max_abs_error"] < el.TOLERANCE
    assert len(result["rows"]) >= 15
    assert result["rows"][-1]["end_shortening"] > 0.84


@pytest.mark.slow
def test_full_damped_beam_tables_ii_iv():
    result, _ = db.validate()
    for r in result["rows"] + result["convergence"]:
        assert r["pass"], r
    conv = {r["particles"]: r["damping_ratio_sim"] for r in result["convergence"]}
    assert conv[21] < conv[51] < conv[71] < db.theory(db.Beam(), 2000).damping_ratio
    assert round(conv[21], 4) == db.PAPER_TABLE_IV[21]
