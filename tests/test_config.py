"""Run descriptions: keys, both forms of each quantity, and bad input refused up front."""

from __future__ import annotations

import math

import pytest

from sheetfold import config
from sheetfold.cli import main
from sheetfold.params import ParameterError

from conftest import ROOT

DYNAMIC = ROOT / "examples" / "dynamic.toml"


def test_examples_resolve_to_the_papers_cases():
    dyn = config.load(DYNAMIC)
    d = dyn.derived
    assert d.height_lc == pytest.approx(9.0)
    assert d.froude == pytest.approx(0.5)
    assert d.viscosity_ratio == pytest.approx(2.0)
    assert d.gravitobending_length == pytest.approx(0.03994, rel=1e-3)  # docs/paper-notes.md, Table I
    assert d.viscosity_scale == pytest.approx(270.0, rel=1e-3)
    qs = config.load(ROOT / "examples" / "quasistatic.toml")
    assert qs.derived.froude == pytest.approx(0.01)
    # the main job: the dynamic case itself, only the method, sleeping and the stop differ
    steady = config.load(ROOT / "examples" / "steady.toml")
    assert steady.sheet == dyn.sheet and steady.feed == dyn.feed
    assert (steady.numerics.method, steady.numerics.sleeping, steady.run.until) == \
        ("fast", True, "steady")


def test_si_and_nondimensional_forms_agree():
    a = config.load(DYNAMIC)
    b = config.load(DYNAMIC, [])
    si = config.to_dict(a)
    again = config.from_dict(si)
    assert again == a == b
    assert again.feed.speed == pytest.approx(0.5 * math.sqrt(9.81 * a.feed.height))


def test_set_overrides_any_key():
    p = config.load(DYNAMIC, ["feed.froude=1.5", "numerics.friction_model=kinetic",
                              "sheet.thickness=2e-4"])
    assert p.derived.froude == pytest.approx(1.5)
    assert p.numerics.options.friction_model == "kinetic"
    assert p.sheet.thickness == 2e-4


BAD = [
    (["sheet.youngs_modulus=0"], "sheet.youngs_modulus", "> 0"),
    (["sheet.thickness=-1e-4"], "sheet.thickness", "> 0"),
    (["sheet.density=nan"], "sheet.density", "finite"),
    (["feed.height_lc=0"], "feed.height", "> 0"),
    (["feed.froude=-0.5"], "feed.froude", "> 0"),
    (["sheet.viscosity_ratio=-1"], "sheet.viscosity_ratio", ">= 0"),
    (["numerics.numerical_damping=-0.1"], "numerics.numerical_damping", ">= 0"),
    (["numerics.spacing_lc=0.5"], "numerics.spacing_lc", "30-degree"),
    (["numerics.dt=1e-5"], "numerics.dt", "stability limit"),
    (["numerics.bogus=1"], "numerics.bogus", "known key"),
    (["sheet.thickness=\"thin\""], "sheet.thickness", "a number"),
    (["numerics.method=\"magic\""], "numerics.method", "one of"),
    (["numerics.insertion=\"sometimes\""], "numerics.insertion", "one of"),
    (["feed.speed=1.0"], "feed.froude", "absent when feed.speed"),  # the file gives froude
    (["run.frames=0"], "run.frames", ">= 1"),
    (["run.frames=2.5"], "run.frames", "integer"),
]


@pytest.mark.parametrize("overrides,key,valid", BAD)
def test_bad_input_names_key_value_and_range(overrides, key, valid):
    with pytest.raises(ParameterError) as err:
        config.load(DYNAMIC, overrides)
    msg = str(err.value)
    assert key in msg and valid in msg
    assert err.value.key == key
    value = config.parse_value(overrides[0].split("=", 1)[1])
    if key.endswith(overrides[0].split("=")[0].split(".")[1]) and isinstance(value, float):
        if not math.isnan(value):
            assert float(err.value.value) == pytest.approx(value)


def test_cli_refuses_bad_input_with_status_2_and_no_traceback(tmp_path, capsys):
    code = main(["run", str(DYNAMIC), "--out", str(tmp_path / "r"), "--set",
                 "sheet.youngs_modulus=-3", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "sheet.youngs_modulus" in err and "-3" in err and "> 0" in err
    assert "Traceback" not in err
    assert not (tmp_path / "r").exists()  # refused before any work


def test_unknown_section_and_bad_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[shet]\nthickness = 1\n")
    with pytest.raises(ParameterError, match="shet"):
        config.load(bad)
    bad.write_text("[sheet\n")
    with pytest.raises(ParameterError, match="valid TOML"):
        config.load(bad)
