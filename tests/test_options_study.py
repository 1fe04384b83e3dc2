"""``sheetfold options-study`` on the sweep engine: each variant is the configuration the
variant's overrides give, the variants run as cached cases, and a second run recomputes
nothing and gives the same table."""

from __future__ import annotations

import json

from sheetfold import cli, config
from sheetfold.studies import options


def test_each_case_is_the_variants_configuration():
    base = ["numerics.spacing_lc=0.13"]
    names = list(options.variants())
    spec = options.sweep_spec(base, 3.0, names)
    points = spec.points()
    assert len(points) == len(names)
    for name, point in zip(names, points):
        want = config.load(options.ROOT_EXAMPLE, [*base, *options.variants()[name],
                                                  "run.fed_length_lc=3.0", "run.frames=200"])
        assert config.from_dict(spec.run_dict(point.assign)) == want, name


def _mtimes(cache):
    return {p.parent.name: p.stat().st_mtime_ns for p in cache.glob("cases/*/summary.json")}


def test_options_study_runs_cached_cases(tmp_path, capsys):
    out, cache = tmp_path / "out", tmp_path / "cache"
    args = ["options-study", "--fed-length-lc", "0.3", "--set", "numerics.spacing_lc=0.13",
            "--out", str(out), "--cache", str(cache), "--jobs", "1"]
    assert cli.main(args) == 0
    first = json.loads((out / "options.json").read_text())
    # the base sets spacing_lc, no variant does: all of them ran, as cases of one sweep
    assert list(first["rows"]) == list(options.variants())
    assert all(r["status"] == "completed" for r in first["rows"].values())
    before = _mtimes(cache)
    assert len(before) == len(first["rows"])
    assert cli.main(args) == 0
    second = json.loads((out / "options.json").read_text())
    assert _mtimes(cache) == before  # nothing ran again
    assert json.dumps(second) == json.dumps(first)
    assert "| default |" in capsys.readouterr().out
