"""The pure helpers of bench/compare_checkouts.py (no timings, no subprocesses)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

PATH = Path(__file__).resolve().parents[1] / "bench" / "compare_checkouts.py"


@pytest.fixture(scope="module")
def cc():
    spec = importlib.util.spec_from_file_location("compare_checkouts", PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_median_skips_missing(cc):
    assert cc.median([3.0, 1.0, 2.0]) == 2.0
    assert cc.median([1.0, None, float("nan"), 4.0]) == 2.5
    assert math.isnan(cc.median([]))


def test_ratio(cc):
    assert cc.ratio(1.1, 1.0) == pytest.approx(1.1)
    assert math.isnan(cc.ratio(1.0, 0.0))
    assert math.isnan(cc.ratio(1.0, float("nan")))


def test_summarise_limits(cc):
    row = cc.summarise([10.0, 11.0, 9.0], [10.4, 10.6, 10.5], 1.05)
    assert row["baseline_median"] == 10.0 and row["candidate_median"] == 10.5
    assert row["ratio"] == pytest.approx(1.05) and row["within"] is True
    # paired ratios: 1.04, 0.9636, 1.1667
    assert row["paired_ratio_median"] == pytest.approx(1.04)
    assert cc.summarise([1.0], [1.3], 1.2)["within"] is False
    assert cc.summarise([1.0], [9.0], None)["within"] is None


def test_table(cc):
    rows = {"reference_ns_per_particle_step": cc.summarise([9.0], [9.18], 1.05),
            "warm_start_fast_s": cc.summarise([2.0], [2.5], None)}
    text = cc.table(rows).splitlines()
    assert text[0].startswith("| metric |") and len(text) == 4
    assert text[2] == ("| reference kernel, ns / particle-step | 9 | 9.18 | 1.02 | 1.02 | 1.05 "
                       "| yes |")
    assert text[3].endswith("| - | - |")


def _run(**kw):
    base = {"positions_sha256": "a" * 64, "velocities_sha256": "b" * 64,
            "energy": {"work_boundary": 1.0, "residual": 0.0}, "touchdowns": 3, "n_folds": 2,
            "steady": {"reached": False}, "steps": 10, "dt": 1e-5, "n_particles": 5,
            "config_sha256": "c"}
    return {**base, **kw}


def test_compare_results(cc):
    same = cc.compare_results([_run(), _run()], [_run()])
    assert same["identical"] and same["baseline_repeats_identical"] and same["config_same"]
    # a ledger slot the candidate adds (e.g. a new force's dissipation) is listed, not a diff
    extra = cc.compare_results([_run()], [_run(energy={"work_boundary": 1.0, "residual": 0.0,
                                                       "dissipated_air": 0.0})])
    assert extra["identical"] and extra["energy_keys_only_candidate"] == ["dissipated_air"]
    diff = cc.compare_results([_run()], [_run(positions_sha256="d" * 64), _run()])
    assert not diff["identical"] and not diff["candidate_repeats_identical"]
    assert [k for k, ok in diff["fields"].items() if not ok] == ["positions_sha256"]
    assert "positions_sha256" in cc.results_table({"x": diff})
