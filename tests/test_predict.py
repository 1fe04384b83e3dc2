"""``sheetfold predict``: no fits -> exit 2 naming the file; the laws on synthetic fits with
known coefficients (regimes, interpolation over viscosity, warnings outside the fits); and
against fresh simulations at points not used in the fits (tiny settings here; the committed
full-settings fits in the slow test)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sheetfold import cli, config, simulate
from sheetfold.analysis.folds import summarise_run
from sheetfold.studies import predict as pr
from sheetfold.studies.cases import refold
from sheetfold.studies.speed_sweep import speed_base, speed_case
from sheetfold.sweep.spec import assign_keys

ROOT = Path(__file__).resolve().parents[1]
PHI = {0.0: 5.0, 4.0: 3.0}
P, Q, M, N, LFC, PLATEAU = 0.46, -0.15, 0.23, 0.05, 4.65, 0.92


def _synthetic(folder: Path) -> Path:
    """Fits with known coefficients: l_f = 8 (Fr <= 0.3), phi/Fr above Fr = 1, log-linear
    in between; phi = 5 at mu = 0 and 3 at mu/mu_* = 4."""
    folder.mkdir(parents=True, exist_ok=True)
    frs = [0.2, 0.3, 0.6, 1.0, 2.0, 4.0]

    def lf(fr, phi):
        if fr <= 0.3:
            return 8.0
        if fr >= 1.0:
            return phi / fr
        t = math.log(fr / 0.3) / math.log(1 / 0.3)
        return math.exp((1 - t) * math.log(8.0) + t * math.log(phi))

    sweep = {"settings": {"inertial_ratio": 10.0, "height_lc": 9.0},
             "phi": [{"viscosity_ratio": mu, "phi": phi, "froude_min": 2.0, "froude_max": 4.0}
                     for mu, phi in PHI.items()],
             "curves": [{"viscosity_ratio": mu, "points": [
                 {"froude": fr, "fold_length_lc": lf(fr, phi)} for fr in frs]}
                 for mu, phi in PHI.items()]}
    geo = {"m": M, "n": N, "p": P, "q": Q, "critical_fold_length_lc": LFC,
           "height_plateau_lc": PLATEAU}
    (folder / "speed-sweep.json").write_text(json.dumps(sweep))
    (folder / "geometry.json").write_text(json.dumps(geo))
    return folder


def _run(args, capsys):
    rc = cli.main(["predict", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_no_fits_exit_2_naming_the_file(tmp_path, capsys):
    rc, out, err = _run(["--results", str(tmp_path), "--set", "feed.froude=1"], capsys)
    assert rc == 2
    assert str(tmp_path / "speed-sweep.json") in err and "never invents" in err
    (tmp_path / "speed-sweep.json").write_text(json.dumps({"phi": [{"phi": 3.0}]}))
    rc, out, err = _run(["--results", str(tmp_path)], capsys)
    assert rc == 2 and str(tmp_path / "geometry.json") in err


def test_inertial_law_on_synthetic_fits(tmp_path, capsys):
    res = _synthetic(tmp_path / "r")
    rc, out, err = _run(["--results", str(res), "--json", "--set", "feed.froude=3.0",
                         "--set", "sheet.viscosity_ratio=2.0"], capsys)
    assert rc == 0, err
    r = json.loads(out)
    phi = 4.0  # halfway between 5 and 3
    assert r["phi"] == pytest.approx(phi)
    assert r["fold_length_lc"] == pytest.approx(phi / 3.0)
    assert r["fold_width_lc"] == pytest.approx(P * phi / 3 + Q)
    assert r["fold_height_lc"] == pytest.approx(M * phi / 3 + N)
    assert r["morphology"] == "point" and r["regime"] == "inertial"
    assert r["critical_froude_eq16"] == pytest.approx(phi / LFC)
    assert r["warnings"] == []
    assert r["elapsed_ms"] < 50
    assert r["fold_length"] == pytest.approx(r["fold_length_lc"] * r["input"]["l_c"])


def test_gravitational_regime_and_warnings(tmp_path, capsys):
    res = _synthetic(tmp_path / "r")
    rc, out, _ = _run(["--results", str(res), "--json", "--set", "feed.froude=0.25",
                       "--set", "sheet.viscosity_ratio=0"], capsys)
    r = json.loads(out)
    assert r["fold_length_lc"] == pytest.approx(8.0)
    assert r["regime"] == "gravitational" and r["morphology"] == "line"
    assert r["fold_height_lc"] == pytest.approx(PLATEAU)
    assert r["warnings"] == []
    # outside: slower than the slowest run, more viscous than the most viscous, another H
    rc, out, _ = _run(["--results", str(res), "--json", "--set", "feed.froude=0.05",
                       "--set", "sheet.viscosity_ratio=9", "--set", "feed.height_lc=12"], capsys)
    r = json.loads(out)
    w = " ".join(r["warnings"])
    assert "below the slowest" in w and "outside the simulated viscosities" in w
    assert "H/l_c = 12" in w
    assert r["fold_length_lc"] == pytest.approx(8.0)
    rc, out, _ = _run(["--results", str(res), "--json", "--set", "feed.froude=8"], capsys)
    r = json.loads(out)
    assert r["fold_length_lc"] == pytest.approx(5.0 / 8) and "extrapolated" in r["warnings"][0]


def test_between_speeds_interpolates_the_curves(tmp_path, capsys):
    res = _synthetic(tmp_path / "r")
    rc, out, _ = _run(["--results", str(res), "--json", "--set", "feed.froude=0.6",
                       "--set", "sheet.viscosity_ratio=0"], capsys)
    r = json.loads(out)
    t = math.log(2.0) / math.log(1 / 0.3)
    assert r["fold_length_lc"] == pytest.approx(math.exp((1 - t) * math.log(8) + t * math.log(5)))
    assert r["regime"] == "inertio-gravitational"
    rc, out, _ = _run(["--results", str(res), "--set", "feed.froude=0.6"], capsys)
    assert "regime: inertio-gravitational" in out and " ms)" in out


# ----------------------------------------------------------------------------- fresh simulations

def _fresh(settings: dict, froude: float, mu: float, folder: Path) -> dict:
    """A new simulation at (Fr, mu) with a study's per-speed numerics and fold definition."""
    run = assign_keys(speed_base(settings), {"sheet.viscosity_ratio": mu,
                                              **speed_case(settings, froude)})
    out = folder / f"fr{froude}-mu{mu}"
    res = simulate(config.from_dict(run), out, analyse=summarise_run)
    if settings.get("fold_definition", "alternating") == "touchdown":
        return res.summary["steady"]
    return refold(out, settings["steady_folds"])[1]


@pytest.fixture(scope="module")
def quick_fits(tmp_path_factory):
    base = tmp_path_factory.mktemp("predict")
    # one case cache for the session: test_reproduce.py's quick studies run the same cases
    out, cache = base / "out", tmp_path_factory.getbasetemp() / "reproduce-quick-cache"
    assert cli.main(["reproduce", "speed-sweep", "geometry", "--preset", "quick", "--out",
                     str(out), "--cache", str(cache), "--quiet", "--no-figure"]) == 0
    return out


def test_predict_against_fresh_simulations_tiny_settings(quick_fits, tmp_path):
    """Points between the fitted speeds and viscosities, simulated afresh with the same
    (tiny) numerics: the fold length within the fold-to-fold scatter of these short runs."""
    sweep = json.loads((quick_fits / "speed-sweep.json").read_text())
    fitted = pr.load_fits(quick_fits)
    for fr, mu in ((1.2, 1.0), (1.7, 0.5)):
        problem = config.from_dict({"sheet": {"viscosity_ratio": mu}, "feed": {"froude": fr}})
        want = pr.predict(problem, fitted)
        got = _fresh(sweep["settings"], fr, mu, tmp_path)
        assert got["fold_length_lc"] == pytest.approx(want["fold_length_lc"], rel=0.35), (fr, mu)
        assert got["fold_width_lc"] == pytest.approx(want["fold_width_lc"], rel=0.4), (fr, mu)


@pytest.mark.slow
def test_predict_against_fresh_simulations_full_settings(tmp_path):
    """The committed fits (results/) against new full-settings runs at points not in them."""
    results = ROOT / "results"
    if not (results / "speed-sweep.json").exists():
        pytest.skip("no committed results/speed-sweep.json")
    sweep = json.loads((results / "speed-sweep.json").read_text())
    if sweep.get("preset") != "full":
        pytest.skip("committed results are not full-settings")
    fitted = pr.load_fits(results)
    for fr, mu in ((0.33, 1.3), (0.95, 2.8), (2.6, 5.0)):
        problem = config.from_dict({"sheet": {"viscosity_ratio": mu}, "feed": {"froude": fr}})
        want = pr.predict(problem, fitted)
        got = _fresh(sweep["settings"], fr, mu, tmp_path)
        assert got["fold_length_lc"] == pytest.approx(want["fold_length_lc"], rel=0.1), (fr, mu)
        assert got["fold_width_lc"] == pytest.approx(want["fold_width_lc"], rel=0.12), (fr, mu)
        assert got["fold_height_lc"] == pytest.approx(want["fold_height_lc"], rel=0.12), (fr, mu)
        if abs(want["fold_length_lc"] / want["critical_fold_length_lc"] - 1) > 0.1:
            assert got["morphology"] == want["morphology"], (fr, mu)
