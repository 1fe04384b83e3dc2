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


def _child(job, case, value, **kw):
    """A fake child result with every field :func:`aggregate` reads."""
    r = {"job": job, "case": case, "sheetfold_file": "/x/src/sheetfold/__init__.py",
         "import_seconds": 0.5, "import_cpu_seconds": 0.4, "process_wall_seconds": 3.0, "cache_files_before": 0,
         "cache_files_after": 5, **kw}
    if job == "timing":
        r.update(_run(), ns_per_particle_step=value, wall_seconds_per_simulated_second=value,
                 ns_per_particle_step_cpu=value, total_seconds=2.0,
                 wall_seconds_per_simulated_second_cpu=value)
    else:
        r.update(first_seconds=value + 0.1, compile_seconds=value, compile_cpu_seconds=value,
                 import_plus_compile_seconds=value + 0.5, repeat_identical=True, tiny=_run())
    return r


def test_aggregate(cc):
    names = {"reference": ("timing", "reference"), "fast": ("timing", "fast"),
             "cold_reference": ("startup", "reference"), "warm_reference": ("startup", "reference"),
             "cold_fast": ("startup", "fast"), "warm_fast": ("startup", "fast")}
    runs = {n: {"baseline": [_child(j, c, 10.0), _child(j, c, 12.0)],
                "candidate": [_child(j, c, 11.0), _child(j, c, 13.0)]}
            for n, (j, c) in names.items()}
    metrics, extra, results, checks = cc.aggregate(runs)
    assert set(metrics) == set(cc.METRICS)
    assert metrics["reference_ns_per_particle_step"]["ratio"] == pytest.approx(12 / 11)
    assert metrics["reference_ns_per_particle_step"]["within"] is False
    assert metrics["cold_compile_fast_s"]["within"] is True
    assert all(r["identical"] for r in results.values())
    assert checks["cold_cache_was_empty"] and checks["startup_repeat_identical"]
    assert not any(checks["compile_at_import"].values())
    assert extra["cold_fast_import_plus_compile_seconds"]["candidate_median"] == 12.5
