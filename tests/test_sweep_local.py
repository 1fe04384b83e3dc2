"""Sweeps on the local process pool: tables, skipping, --force, failures, interrupt/resume,
bisection.  Every case is a tiny run (~0.1-4 s)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sheetfold import cli, io
from sheetfold.simulation import UnstableRunError
from sheetfold.sweep import cases, engine, runner, spec as sp

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "examples" / "dynamic.toml"


def sweep_file(tmp_path: Path, body: str, fed_length_lc: float = 0.3, extra: str = "",
               frames: int = 5) -> Path:
    f = tmp_path / "sweep.toml"
    f.write_text(f"""
base = "{BASE}"
[base_overrides]
"numerics.spacing_lc" = 0.13
"numerics.contact_stiffness_factor" = 10.0
"run.fed_length_lc" = {fed_length_lc}
"run.frames" = {frames}
{extra}
{body}
""")
    return f


def wait_for(cond, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def task_for(spec, **coords):
    return next(t for t in engine.plan(spec).initial()
                if all(t.coords[k] == v for k, v in coords.items()))


def mtimes(out: Path) -> dict[str, float]:
    return {p.parent.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*/case.json")}


def test_sweep_tables_skip_and_force(tmp_path, capsys):
    xr = pytest.importorskip("xarray")
    pd = pytest.importorskip("pandas")
    f = sweep_file(tmp_path, """
[sweep]
workers = 2
[grid]
"feed.froude" = [0.5, 1.0, -1.0]
"sheet.viscosity_ratio" = [0, 2]
""")
    out = tmp_path / "out"
    assert cli.main(["sweep", str(f), "--out", str(out), "--quiet"]) == 1  # 2 invalid cases
    text = capsys.readouterr().out
    assert "4 completed" in text and "2 failed" in text and "2 invalid" in text
    assert "feed.froude" in text  # the failure says which key and why
    df = pd.read_csv(out / "cases.csv")
    assert len(df) == 6
    assert sorted(df.status) == ["completed"] * 4 + ["invalid"] * 2
    bad = df[df.status == "invalid"]
    assert (bad.froude == -1.0).all() and bad.error.str.contains("feed.froude").all()
    ok = df[df.status == "completed"]
    assert (ok.steps > 0).all() and (ok.n_particles > 0).all()
    for k in cases.STEADY:
        assert k in df.columns
    for cid in ok.id:
        folder = out / "cases" / cid
        rec = json.loads((folder / "case.json").read_text())
        assert rec["final"] and rec["status"] == "completed"
        assert (folder / io.TRAJECTORY).exists() and (folder / io.SUMMARY).exists()
    with xr.open_dataset(out / "dataset.nc") as ds:
        assert dict(ds.sizes) == {"froude": 3, "viscosity_ratio": 2}
        assert str(ds.status.sel(froude=-1.0, viscosity_ratio=0).values) == "invalid"
        assert int(ds.steps.sel(froude=1.0, viscosity_ratio=2)) > 0
    before = mtimes(out)

    rep = engine.run_sweep(sp.load(f), out, progress=False)
    assert rep.skipped == 4 and rep.ran == 0
    after = mtimes(out)
    assert all(after[k] == before[k] for k in ok.id)

    rep = engine.run_sweep(sp.load(f), out, progress=False, force=True)
    assert rep.ran == 4 and rep.skipped == 0
    forced = mtimes(out)
    assert all(forced[k] != before[k] for k in ok.id)


def test_failures_are_recorded_and_the_sweep_goes_on(tmp_path):
    """A case killed by a signal, one past its time limit and an invalid one are recorded
    with their errors; the others complete."""
    f = sweep_file(tmp_path, """
[sweep]
workers = 2
case_timeout = 8.0
[grid]
"feed.froude" = [4.0, 0.1, 0.11, -1.0]
""", fed_length_lc=60.0)  # ~2 s at froude 4 (margin for a loaded machine); ~60 s at 0.1: killed at 8 s
    # (at 30 l_c the froude-0.1 case once completed within the 8 s in a clean clone's CI run,
    # cause not found: twice as long, it is far from the limit)
    s = sp.load(f)
    out = tmp_path / "out"
    victim = task_for(s, froude=0.11)
    box = {}
    th = threading.Thread(target=lambda: box.update(r=engine.run_sweep(s, out, progress=False)))
    th.start()
    try:
        rec = wait_for(lambda: (lambda r: r if r and r.get("status") == "running" else None)(
            cases.read_record(out / "cases" / victim.id)), 30, "the victim case to start")
        os.kill(rec["pid"], signal.SIGKILL)
    finally:
        th.join(60)
    assert not th.is_alive()
    rep = box["r"]
    status = {r["froude"]: r["status"] for r in rep.rows}
    assert status == {4.0: "completed", 0.1: "timeout", 0.11: "killed", -1.0: "invalid"}
    errors = {r["froude"]: r["error"] for r in rep.rows}
    assert "SIGKILL" in errors[0.11] and "case_timeout" in errors[0.1]
    text = rep.text(s.coord_names)
    assert "3 failed" in text and victim.id in text and "SIGKILL" in text


def _sigint_default() -> None:
    # As from a terminal: a test runner started in the background (CI) may have SIGINT
    # ignored, and the sweep would inherit that and never see the Ctrl-C.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("signum,group", [
    (signal.SIGINT, True),    # Ctrl-C: the sweep and its case processes
    (signal.SIGTERM, False),  # `kill PID`: the driver alone, which stops its cases
    (signal.SIGHUP, True),    # a closed terminal: the whole process group
], ids=["SIGINT-group", "SIGTERM-driver", "SIGHUP-group"])
def test_interrupted_sweep_resumes(tmp_path, signum, group):
    f = sweep_file(tmp_path, """
[sweep]
workers = 1
[grid]
"feed.froude" = [2.0, 0.2, 1.5]
""", fed_length_lc=25.0, frames=40, extra='"run.checkpoint_seconds" = 0.2')
    s = sp.load(f)
    out = tmp_path / "out"
    first, slow, last = (task_for(s, froude=v) for v in (2.0, 0.2, 1.5))
    proc = subprocess.Popen([sys.executable, "-m", "sheetfold.cli", "sweep", str(f), "--out",
                             str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True, preexec_fn=_sigint_default)
    try:
        wait_for(lambda: (out / "cases" / slow.id / io.CHECKPOINT).exists(), 60,
                 "a checkpoint of the slow case")
        if group:
            os.killpg(proc.pid, signum)
        else:
            os.kill(proc.pid, signum)
        text = proc.communicate(timeout=60)[0].decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signum, text
    assert "interrupted" in text and "Traceback" not in text
    assert cases.read_record(out / "cases" / first.id)["status"] == "completed"
    rec = cases.read_record(out / "cases" / slow.id)
    assert rec["status"] == "interrupted" and not rec["final"]
    assert not cases.is_finished(cases.read_record(out / "cases" / last.id))
    assert (out / "cases.csv").exists()
    t_first = (out / "cases" / first.id / "case.json").stat().st_mtime_ns

    # restarted by the same command: the same sweep, so the folder is resumed, not refused
    assert cli.main(["sweep", str(f), "--out", str(out), "--quiet"]) == 0
    rep = json.loads((out / "sweep.json").read_text())
    assert rep["name"] == s.name
    assert (out / "cases" / first.id / "case.json").stat().st_mtime_ns == t_first
    assert "1 already done, skipped" in (out / "report.txt").read_text()
    rec = cases.read_record(out / "cases" / slow.id)
    assert rec["status"] == "completed" and rec["resumed"] is True
    summary = json.loads((out / "cases" / slow.id / io.SUMMARY).read_text())
    assert summary["stats"]["fed_length"] == pytest.approx(
        summary["parameters"]["run"]["fed_length"], rel=0.05)


def test_out_holding_a_different_sweep_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    a = sweep_file(tmp_path, '[grid]\n"feed.froude" = [4.0]')
    assert cli.main(["sweep", str(a), "--out", str(out), "--quiet"]) == 0
    (done,) = out.glob("cases/*/case.json")
    t_done = done.stat().st_mtime_ns
    capsys.readouterr()

    other = tmp_path / "other"
    other.mkdir()
    b = sweep_file(other, '[grid]\n"feed.froude" = [3.0]')
    assert cli.main(["sweep", str(b), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "--force" in err and "resume" in err and str(a) in err
    assert done.stat().st_mtime_ns == t_done  # nothing of the first sweep was touched
    assert json.loads((out / "sweep.json").read_text())["sweep_file"] == str(a)
    # a different base (--set) is a different sweep as well
    assert cli.main(["sweep", str(a), "--out", str(out), "--quiet",
                     "--set", "run.frames=6"]) == 2

    # the same sweep again: resumed, nothing recomputed
    assert cli.main(["sweep", str(a), "--out", str(out), "--quiet"]) == 0
    assert "1 already done, skipped" in capsys.readouterr().out
    assert done.stat().st_mtime_ns == t_done

    # --force replaces it: only the new sweep's case is left
    assert cli.main(["sweep", str(b), "--out", str(out), "--quiet", "--force"]) == 0
    assert not done.exists()
    assert len(list(out.glob("cases/*/case.json"))) == 1
    assert json.loads((out / "sweep.json").read_text())["sweep_file"] == str(b)


def test_the_api_without_guard_shares_a_folder_as_a_case_cache(tmp_path):
    # sheetfold reproduce runs several sweeps over one case cache: run_sweep itself (without
    # guard_out, which the command line sets) rewrites the tables and keeps every case
    out = tmp_path / "out"
    a = sp.load(sweep_file(tmp_path, '[grid]\n"feed.froude" = [4.0]'))
    assert engine.run_sweep(a, out, progress=False).ok
    (done,) = out.glob("cases/*/case.json")
    b = sp.load(sweep_file(tmp_path, '[grid]\n"feed.froude" = [4.0, 3.0]'))
    rep = engine.run_sweep(b, out, progress=False)
    assert rep.ok and rep.skipped == 1 and rep.ran == 1
    assert done.exists()


def test_out_that_is_a_file_or_a_run_is_refused(tmp_path, capsys):
    f = sweep_file(tmp_path, '[grid]\n"feed.froude" = [4.0]')
    path = tmp_path / "taken"
    path.write_text("a file")
    assert cli.main(["sweep", str(f), "--out", str(path), "--quiet"]) == 2
    assert str(path) in capsys.readouterr().err
    assert path.read_text() == "a file"
    run = tmp_path / "run"
    run.mkdir()
    (run / io.SUMMARY).write_text("{}")
    assert cli.main(["sweep", str(f), "--out", str(run), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(run) in err and io.SUMMARY in err
    assert not (run / "cases").exists()


def test_bisection_end_to_end(tmp_path):
    """Bisect the Froude number where the step count of a tiny run drops below 50000 (it is
    ~32500 / froude): the bracket must straddle the flip, in the tables and the dataset."""
    xr = pytest.importorskip("xarray")
    f = sweep_file(tmp_path, """
[sweep]
workers = 2
[grid]
"sheet.viscosity_ratio" = [0, 2]
[bisect]
key = "feed.froude"
lo = 0.2
hi = 2.0
tol = 0.1
predicate = "steps < 50000"
""")
    s = sp.load(f)
    out = tmp_path / "out"
    rep = engine.run_sweep(s, out, progress=False)
    assert rep.ok, rep.text(s.coord_names)
    by_froude = {}
    for r in rep.rows:
        by_froude.setdefault(r["viscosity_ratio"], {})[r["froude"]] = r["steps"]
    for b in rep.bisect:
        assert b["bisect_status"] == "converged"
        lo, hi = b["froude_lo"], b["froude_hi"]
        assert hi - lo <= 0.1 and lo < b["froude_critical"] < hi
        steps = by_froude[b["viscosity_ratio"]]
        assert steps[lo] >= 50000 > steps[hi]
        assert b["n_cases"] == len(steps)
    with xr.open_dataset(out / "dataset.nc") as ds:
        assert ds.froude_critical.dims == ("viscosity_ratio",)
        assert (ds.froude_critical > 0.4).all() and (ds.froude_critical < 0.9).all()
    assert (out / "bisect.csv").exists()
    again = engine.run_sweep(s, out, progress=False)  # replayed from the finished cases
    assert again.ran == 0 and again.bisect == rep.bisect
    from sheetfold.sweep import plot

    assert [p.name for p in plot.plot(out)] == ["phase.png"]


# -- the case runner, in-process ------------------------------------------------------------

def _payload(tmp_path):
    s = sp.parse({"base_overrides": {"numerics.spacing_lc": 0.13,
                                     "numerics.contact_stiffness_factor": 10.0,
                                     "run.fed_length_lc": 0.05, "run.frames": 2},
                  "grid": {"feed.froude": [1.0]}})
    return engine.plan(s).initial()[0].payload()


class _FakeResult:
    summary = {"status": "unstable", "stats": {"steps": 3}, "folds": {"touchdowns": 0}}


def test_runner_records_unstable_and_errors(tmp_path, monkeypatch):
    payload = _payload(tmp_path)

    def unstable(*a, **k):
        raise UnstableRunError("runaway strain 0.9 at segment 3", _FakeResult())

    monkeypatch.setattr(runner, "simulate", unstable)
    rec = runner.execute(payload, tmp_path / "a")
    assert rec["status"] == "unstable" and rec["final"] and "runaway" in rec["error"]["message"]
    assert rec["summary"]["stats"]["steps"] == 3
    assert cases.read_record(tmp_path / "a") == json.loads(json.dumps(rec))

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(runner, "simulate", boom)
    rec = runner.execute(payload, tmp_path / "b")
    assert rec["status"] == "error" and "disk on fire" in rec["error"]["traceback"]

    rec = runner.execute({**payload, "sheetfold_version": "0.0.0"}, tmp_path / "c")
    assert rec["status"] == "error" and rec["error"]["type"] == "VersionMismatch"


def test_failing_fold_analysis_does_not_fail_the_run(monkeypatch):
    folds = pytest.importorskip("sheetfold.analysis.folds")

    def broken(*a, **k):
        raise ValueError("no folds")

    monkeypatch.setattr(folds, "summarise_run", broken)
    assert runner.analyser()(None, None, {}) == {"analysis_error": "ValueError: no folds"}


def test_one_sweep_at_a_time_per_folder(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    f = sweep_file(tmp_path, '[grid]\n"feed.froude" = [1.0]')
    out = tmp_path / "out"
    out.mkdir()
    with open(out / engine.LOCK, "a+") as held:
        fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(sp.SweepError) as e:
            engine.run_sweep(sp.load(f), out, progress=False)
        assert e.value.key == "--out"
