"""``sheetfold plot`` / ``sheetfold animate`` and the plotting library (sheetfold.plotting)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

import sheetfold
from sheetfold import config, plotting
from sheetfold.cli import main
from sheetfold.io import SUMMARY, TRAJECTORY, Trajectory, TrajectoryWriter
from sheetfold.params import ParameterError

ROOT = Path(__file__).resolve().parents[1]
LC = 0.04  # l_c of the synthetic trajectory [m]
H = 9 * LC


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A tiny real run (0.3 l_c fed, 10 frames): a few seconds."""
    out = tmp_path_factory.mktemp("run")
    problem = config.load(ROOT / "examples" / "dynamic.toml",
                          ["run.fed_length_lc=0.3", "run.frames=10", "numerics.spacing_lc=0.13"])
    sheetfold.simulate(problem, out)
    return out


def _synthetic(folder: Path, frames: int = 12) -> Path:
    """A hand-made trajectory: a sheet hanging from (0, H) and curling onto the ground."""
    folder.mkdir(parents=True, exist_ok=True)
    a0, v0 = H / 20, 0.9
    cfg = {"feed": {"height": H, "speed": v0}, "numerics": {"spacing": a0}}
    w = TrajectoryWriter(folder / TRAJECTORY, 64, attrs={
        "config": json.dumps(cfg), "gravitobending_length": LC, "spacing": a0, "dt": 1e-6,
        "sheetfold_version": sheetfold.__version__})
    for k in range(frames):
        n = 21 + k
        s = np.arange(n)[::-1] * a0  # arclength from the feed; particle 0 is the free end
        bend = 0.15 * k / frames
        x = np.where(s < H, 0.0, np.sin(bend * (s - H) / a0) * (s - H))
        y = np.maximum(H - s, 0.0) + 0.01 * k * (s > H)
        pos = np.column_stack([x, y])
        e = {"kinetic": 1e-3 * k, "gravitational": 0.02 + 1e-4 * k, "axial": 0.0,
             "bending": 2e-4 * k, "contact": 0.0, "dissipated_friction": 1e-4 * k,
             "dissipated_total": 1e-4 * k, "work_boundary": 0.0, "energy_inserted": 1.4e-3 * k,
             "input_total": 1.4e-3 * k, "stored_total": 0.02 + 1.3e-3 * k, "residual": 0.0}
        w.append(0.01 * k, pos, np.zeros_like(pos), e)
    w.set_touchdowns(np.array([0.05]), np.array([3]))
    w.close()
    return folder


@pytest.fixture
def synthetic(tmp_path) -> Path:
    return _synthetic(tmp_path / "synthetic")


def _axes() -> "object":
    fig = Figure(figsize=(4, 5))
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def _line(ax, frame: int):
    lines = [ln for ln in ax.get_lines() if ln.get_gid() == f"sheetfold-frame-{frame}"]
    assert len(lines) == 1, [ln.get_gid() for ln in ax.get_lines()]
    return lines[0]


def _no_temporaries(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if ".tmp" in p.name]


# ---- library ---------------------------------------------------------------------------

@pytest.mark.parametrize("which", ["synthetic", "real"])
def test_snapshot_lines_are_positions_over_lc(which, synthetic, run_dir):
    traj = Trajectory(synthetic if which == "synthetic" else run_dir)
    lc = traj.attrs["gravitobending_length"]
    k = len(traj) // 2
    ax = plot_axes = _axes()
    plotting.plot_snapshots(traj, plot_axes, times=[traj.time[k], traj.time[-1]])
    np.testing.assert_allclose(_line(ax, k).get_xydata(), traj.positions(k) / lc, rtol=1e-12)
    np.testing.assert_allclose(_line(ax, len(traj) - 1).get_xydata(),
                               traj.positions(len(traj) - 1) / lc, rtol=1e-12)
    assert ax.get_xlabel() == r"$x/l_c$" and ax.get_ylabel() == r"$y/l_c$"
    assert ax.get_aspect() == 1.0
    feed = [ln for ln in ax.get_lines() if ln.get_gid() == "sheetfold-feed"][0]
    np.testing.assert_allclose(feed.get_xydata(), [[0.0, traj.config["feed"]["height"] / lc]])
    # the limits hold every drawn snapshot and the ground
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    pos = traj.positions(k) / lc
    assert x0 <= pos[:, 0].min() and pos[:, 0].max() <= x1 and y0 < 0 and pos[:, 1].max() <= y1
    # a colorbar in t, with fed length / l_c on its other side
    assert len(ax.figure.axes) == 2


def test_snapshots_evenly_and_final(synthetic):
    traj = Trajectory(synthetic)
    ax = _axes()
    plotting.plot_snapshots(traj, ax, n=4, colorbar=False)
    gids = [ln.get_gid() for ln in ax.get_lines() if str(ln.get_gid()).startswith("sheetfold-frame")]
    assert len(gids) == 4 and gids[0] == "sheetfold-frame-0" and gids[-1] == f"sheetfold-frame-{len(traj) - 1}"
    ax = _axes()
    plotting.plot_final(traj, ax)
    np.testing.assert_allclose(_line(ax, len(traj) - 1).get_xydata(), traj.positions(-1 % len(traj)) / LC)
    marks = [ln for ln in ax.get_lines() if ln.get_label() == "touchdowns"][0]
    np.testing.assert_allclose(marks.get_xydata(), traj.positions(len(traj) - 1)[[3]] / LC)


def test_energy_panel_plots_the_budget(synthetic):
    traj = Trajectory(synthetic)
    ax = _axes()
    plotting.plot_energy(traj, ax)
    unit = ax.get_ylabel()
    factor = {"energy (J)": 1.0, "energy (mJ)": 1e-3}[unit]
    by_label = {ln.get_label(): ln for ln in ax.get_lines()}
    e = traj.energy
    np.testing.assert_allclose(by_label[r"$D$ (dissipated)"].get_ydata() * factor, e["dissipated_total"])
    np.testing.assert_allclose(by_label[r"$W_\mathrm{in}$ (input)"].get_ydata() * factor, e["input_total"])
    np.testing.assert_allclose(by_label[r"$\Delta E_\mathrm{stored}$"].get_ydata() * factor,
                               e["stored_total"] - e["stored_total"][0], atol=1e-15)
    assert "residual" in by_label and ax.get_xlabel() == r"$t$ (s)"


def test_fed_length_matches_the_run(run_dir):
    traj = Trajectory(run_dir)
    summary = json.loads((run_dir / SUMMARY).read_text())
    assert plotting.fed_length(traj)[-1] == pytest.approx(summary["stats"]["fed_length"], rel=1e-3)
    assert plotting.fed_length(traj)[0] == 0.0


def test_plot_run_writes_a_png(run_dir):
    out = plotting.plot_run(run_dir)
    assert out == run_dir / "snapshots.png" and out.stat().st_size > 20_000
    with Image.open(out) as im:
        im.verify()
    with Image.open(out) as im:
        assert im.format == "PNG" and im.width > 1000 and im.height > 500
        pixels = np.asarray(im.convert("L"), dtype=float)
    assert pixels.std() > 10  # not a blank canvas
    _no_temporaries(run_dir)


def test_animation_gif_and_mp4_frame_counts(run_dir):
    import imageio.v2 as iio
    import imageio.v3 as iio3

    n = len(Trajectory(run_dir))
    gif = plotting.animate_run(run_dir, fmt="gif", max_frames=5, fps=10)
    assert gif == run_dir / "folding.gif"
    frames = iio3.imread(gif, index=None)
    assert frames.shape[0] == 5 and frames.shape[-1] in (3, 4)
    if not plotting.animation._ffmpeg_available():
        pytest.skip("ffmpeg (imageio-ffmpeg) is not available")
    mp4 = plotting.animate_run(run_dir, fps=30)
    assert mp4 == run_dir / "folding.mp4"
    reader = iio.get_reader(mp4, "ffmpeg")
    try:
        assert reader.count_frames() == n
        first = reader.get_data(0)
        assert first.shape[0] % 16 == 0 and first.shape[1] % 16 == 0
    finally:
        reader.close()
    _no_temporaries(run_dir)


def test_mp4_falls_back_to_gif_without_ffmpeg(synthetic, monkeypatch, capsys):
    monkeypatch.setattr(plotting.animation, "_ffmpeg_available", lambda: False)
    out = plotting.animate_run(synthetic, fmt="mp4", max_frames=3)
    assert out == synthetic / "folding.gif" and out.exists()
    assert not (synthetic / "folding.mp4").exists()
    assert "ffmpeg" in capsys.readouterr().err


def test_interrupted_animation_leaves_no_file(synthetic, monkeypatch):
    def broken(tmp, render, traj, which, fps, bar):
        Path(tmp).write_bytes(b"GIF89a half")
        raise KeyboardInterrupt

    monkeypatch.setattr(plotting.animation, "_write_gif", broken)
    with pytest.raises(KeyboardInterrupt):
        plotting.animate_run(synthetic, fmt="gif")
    assert not (synthetic / "folding.gif").exists()
    _no_temporaries(synthetic)


def test_bad_arguments(synthetic, tmp_path):
    with pytest.raises(ParameterError, match="DIR"):
        plotting.plot_run(tmp_path / "missing")
    with pytest.raises(ParameterError, match="--fps"):
        plotting.animate_run(synthetic, fps=0)
    with pytest.raises(ParameterError, match="--format"):
        plotting.animate_run(synthetic, fmt="avi")


# ---- command line ----------------------------------------------------------------------

@pytest.mark.parametrize("command", ["plot", "animate"])
def test_cli_missing_run_folder_exits_2(command, tmp_path, capsys):
    assert main([command, str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert "DIR" in err and "a run folder containing trajectory.h5" in err
    (tmp_path / "empty").mkdir()
    assert main([command, str(tmp_path / "empty")]) == 2


def test_cli_plot_and_animate(synthetic, tmp_path, capsys):
    png = tmp_path / "figs" / "fig.png"
    assert main(["plot", str(synthetic), "--out", str(png)]) == 0
    assert capsys.readouterr().out.strip() == str(png)
    with Image.open(png) as im:
        assert im.format == "PNG"
    gif = tmp_path / "anim.gif"
    assert main(["animate", str(synthetic), "--out", str(gif), "--fps", "12", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    import imageio.v3 as iio3

    assert iio3.imread(gif, index=None).shape[0] == len(Trajectory(synthetic))
    assert main(["animate", str(synthetic), "--fps", "0", "--quiet"]) == 2
