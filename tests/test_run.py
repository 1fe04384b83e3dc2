"""Running to a folder: outputs, Ctrl-C, --resume giving the same answer, instability."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

import sheetfold as sf
from sheetfold import io
from sheetfold import state as st
from sheetfold.cli import main
from sheetfold.integrators import METHODS

from conftest import FAST, ROOT, fast_problem

STATS = ("simulated_seconds", "wall_seconds", "particle_steps", "ns_per_particle_step",
         "steps", "dt")


def test_outputs_are_complete_and_readable(tmp_path):
    problem = fast_problem()
    res = sf.simulate(problem, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "completed"
    for key in STATS:
        assert key in summary["stats"]
    assert summary["stats"]["steps"] == res.state.counts[st.C_STEPS]
    assert summary["parameters"]["feed"]["speed"] == problem.feed.speed
    assert "touchdowns" in summary["folds"]
    traj = io.Trajectory(tmp_path)
    assert len(traj) == problem.run.frames + 1
    assert traj.n[-1] == res.state.n
    np.testing.assert_array_equal(traj.positions(len(traj) - 1), res.positions)
    for term in ("kinetic", "gravitational", "axial", "bending", "contact", "residual",
                 "work_boundary", "energy_inserted", "dissipated_friction"):
        assert len(traj.energy[term]) == len(traj)


def test_interrupt_then_resume_gives_the_uninterrupted_result(tmp_path):
    problem = fast_problem()
    whole = sf.simulate(problem, tmp_path / "whole")

    frames = []

    def ctrl_c(state):
        frames.append(state.time)
        if len(frames) == 5:
            raise KeyboardInterrupt

    part = sf.simulate(problem, tmp_path / "part", on_frame=ctrl_c)
    assert part.status == "interrupted"
    assert json.loads((tmp_path / "part" / "summary.json").read_text())["status"] == "interrupted"
    assert len(io.Trajectory(tmp_path / "part")) == 6  # readable, frames so far
    resumed = sf.simulate(problem, tmp_path / "part", resume=True)
    assert resumed.status == "completed"
    np.testing.assert_array_equal(resumed.positions, whole.positions)
    np.testing.assert_array_equal(resumed.velocities, whole.velocities)
    a, b = io.Trajectory(tmp_path / "whole"), io.Trajectory(tmp_path / "part")
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.positions(len(a) - 1), b.positions(len(b) - 1))
    assert resumed.summary["energy"] == whole.summary["energy"]


def test_resume_refuses_a_different_configuration(tmp_path):
    problem = fast_problem()
    sf.simulate(problem, tmp_path, on_frame=lambda s: (_ for _ in ()).throw(KeyboardInterrupt))
    other = fast_problem("feed.froude=0.6")
    with pytest.raises(sf.ParameterError, match="different parameters"):
        sf.simulate(other, tmp_path, resume=True)


def test_cli_run_and_resume(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", str(ROOT / "examples" / "dynamic.toml"), "--out", str(out), "--quiet"]
    for item in FAST:
        args += ["--set", item]
    assert main(args) == 0
    before = json.loads((out / "summary.json").read_text())
    # resuming a completed run is a no-op with the same answer
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    after = json.loads((out / "summary.json").read_text())
    assert after["energy"] == before["energy"] and after["stats"]["steps"] == before["stats"]["steps"]


def test_instability_stops_with_a_reason_and_keeps_the_frames(tmp_path, monkeypatch):
    real = METHODS["reference"].advance
    frames = {"n": 0}  # frames written after the initial one

    def blow_up(state, c, model, nsteps):
        status = real(state, c, model, nsteps)
        if nsteps > 0 and frames["n"] == 3:  # the kernel call after the third good frame
            state.vel[3, 0] = np.inf
        return status

    monkeypatch.setattr(METHODS["reference"], "advance", staticmethod(blow_up))
    with pytest.raises(sf.UnstableRunError, match="non-finite.*dt") as err:
        sf.simulate(fast_problem(), tmp_path,
                    on_frame=lambda s: frames.__setitem__("n", frames["n"] + 1))
    assert err.value.result.status == "unstable"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "unstable" and "dt" in summary["message"]
    with h5py.File(tmp_path / "trajectory.h5", "r") as f:
        assert f["time"].shape[0] == 4  # the initial frame and three good ones
        assert np.isfinite(f["positions"][3, : f["n"][3]]).all()


def test_cli_unstable_exit_status(tmp_path, monkeypatch, capsys):
    real = METHODS["reference"].advance

    def nan_advance(state, c, model, nsteps):
        status = real(state, c, model, nsteps)
        state.pos[0, 0] = np.nan
        return status

    monkeypatch.setattr(METHODS["reference"], "advance", staticmethod(nan_advance))
    args = ["run", str(ROOT / "examples" / "dynamic.toml"), "--out", str(tmp_path), "--quiet"]
    for item in FAST:
        args += ["--set", item]
    assert main(args) == 3
    assert "unstable" in capsys.readouterr().err


def test_until_steady_stops_when_the_folds_agree(monkeypatch):
    # The wiring: the run asks the fold tracker after each frame and stops when it says
    # steady (the criterion itself is tested in test_folds.py).
    from sheetfold.analysis import folds

    calls = {"n": 0}

    def steady_after_three(self, k=3, **kw):
        calls["n"] += 1
        return calls["n"] >= 3

    monkeypatch.setattr(folds.FoldTracker, "steady_reached", steady_after_three)
    problem = fast_problem("run.until=\"steady\"")
    res = sf.simulate(problem)
    assert res.status == "completed" and res.message.startswith("steady")
    assert len(res.frames) == 4  # the initial frame and three
    assert res.summary["stats"]["fed_length"] < problem.run.fed_length


@pytest.mark.slow
def test_until_steady_on_the_dynamic_case():
    problem = sf.config.load(ROOT / "examples" / "dynamic.toml",
                             ["run.until=\"steady\"", "run.fed_length_lc=120"])
    from sheetfold.analysis.folds import summarise_run

    res = sf.simulate(problem, analyse=summarise_run)
    assert res.message.startswith("steady")
    assert res.summary["steady"]["reached"]
