"""``numerics.method = "quasistatic"``: a fed-sheet run as a path of equilibria.

:func:`simulate_static` is what :func:`..simulation.simulate` runs for this method: the
same inputs (a :class:`..params.Problem`), the same outputs (``config.json``,
``trajectory.h5`` with a frame every ``run.frames``-th of the fed length and at every
touchdown, ``summary.json`` with the fold analysis' ``folds``), and ``quasistatic``: the
first fold by Fig. 2's curves (:mod:`.fold`), the path's limit points, and the checks.
The frames' time is the fed length / V0 (a quasistatic path has no time; the start-up
ramp is not applied).
"""

from __future__ import annotations

import json
import time as _time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import __version__, io
from ..checks import ParameterError
from ..params import Problem
from . import path as qpath
from .energy import Chain, energy, turning_angles
from .fold import first_fold

#: the friction law of landed sheet (docs/quasistatic.md)
FRICTION_LAW = ("stuck: a landed particle keeps the x and y where it touched down while the "
                "ground pushes on it (no Coulomb limit), and is released when the ground "
                "would have to pull")


def refuse_unsupported(problem: Problem) -> None:
    """What the static solver does not model, refused by the key that asks for it."""
    sheet, feed, num, ground = problem.sheet, problem.feed, problem.numerics, problem.ground
    checks = [
        ("sheet.rheology", sheet.rheology, sheet.rheology == "kelvin-voigt",
         "kelvin-voigt (a viscoelastic law has no single equilibrium)"),
        ("sheet.self_contact", sheet.self_contact, not sheet.self_contact, "false"),
        ("ground.belt_speed", ground.belt_speed, not ground.belt_speed, "0 (no belt)"),
        ("feed.angle", feed.angle, feed.angle == 0.0, "0 (a vertical feed)"),
        ("feed.carriage_speed", feed.carriage_speed, feed.carriage_speed == 0.0, "0"),
        ("feed.carriage_amplitude", feed.carriage_amplitude, feed.carriage_amplitude == 0.0,
         "0"),
        ("numerics.bending_form", num.options.bending_form,
         num.options.bending_form == "gradient", "gradient (the paper's form has no energy)"),
        ("run.until", problem.run.until, problem.run.until == "length", "length"),
    ]
    for name, value, ok, expected in checks:
        if not ok:
            raise ParameterError(name, value, expected,
                                 'not supported by numerics.method = "quasistatic"')


def _fed_total(problem: Problem) -> float:
    run = problem.run
    return run.fed_length if run.fed_length is not None else problem.feed.speed * run.duration


def _stored(c: Chain, pos: np.ndarray) -> dict[str, float]:
    length = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    out = {"axial": float(0.5 * c.k_a * np.sum((length - c.a0) ** 2)),
           "bending": float(0.5 * c.k_b / c.a0 * np.sum(turning_angles(pos) ** 2)),
           "gravity": float(c.weight * np.sum(pos[:, 1]))}
    out["stored_total"] = energy(c, pos)
    return out


def _budget(path: qpath.Path) -> dict[str, float]:
    """The path's energy budget [J] (docs/quasistatic.md, "Energy"): stored now = stored at
    the settled start + the feed's work + what inserted particles brought - what the
    snaps and the steps dissipated; the residual is the bookkeeping's round-off."""
    out = _stored(path.chain, path.pos)
    put_in = path.feed_work + path.inserted
    lost = path.dissipated_snaps + path.dissipated_releases + path.dissipated_steps
    out.update({"initial": path.initial_energy, "feed_work": path.feed_work,
                "inserted": path.inserted, "input_total": put_in,
                "dissipated_snaps": path.dissipated_snaps,
                "dissipated_releases": path.dissipated_releases,
                "dissipated_steps": path.dissipated_steps, "dissipated_total": lost,
                "residual": out["stored_total"] - path.initial_energy - put_in + lost})
    return out


def _write_frames(sink, frames: qpath.Frames, c: Chain, v0: float) -> None:
    for fed, pos in zip(frames.fed, frames.pos):
        sink.append(fed / v0, pos, np.zeros_like(pos), _stored(c, pos))


def _report(path: qpath.Path, fold: dict[str, Any]) -> dict[str, Any]:
    """The ``quasistatic`` entry of the summary."""
    from .solve import gravitobending_length

    l_c = gravitobending_length(path.chain)
    if fold.get("closed"):
        from ..studies import paper

        c6 = fold["curve6"]
        fold["mahadevan_keller"] = {
            "width_lc": paper.MK_WIDTH_LC, "height_lc": paper.MK_HEIGHT_LC,
            "width_error": c6["width_from_feed_lc"] / paper.MK_WIDTH_LC - 1.0,
            "height_error": c6["fold_height_lc"] / paper.MK_HEIGHT_LC - 1.0,
            "compared": "curve 6: width_from_feed_lc (far end to the feed plane) and "
                        "fold_height_lc"}
    return {
        "friction_law": FRICTION_LAW,
        "first_fold": fold,
        "snaps": [{"fed_length_lc": j["fed"] / l_c, "moved_lc": j["moved"] / l_c,
                   "step_a0": j["step"] / path.chain.a0,
                   "lowest_eigenvalue_before": j["lowest_eigenvalue"],
                   "dissipated": j["dissipated"]} for j in path.jumps],
        "releases": len(path.releases),
        "newton_iterations": path.newton,
        "max_residual_weights": path.residual,
        "max_friction_ratio": path.max_friction_ratio,
        "max_contact_ratio": path.max_contact_ratio,
    }


def _summary(problem: Problem, path: qpath.Path, frames: qpath.Frames, wall: float,
             tds: list[tuple[float, int, float]], fold: dict[str, Any]) -> dict[str, Any]:
    v0 = problem.feed.speed
    return {
        "sheetfold_version": __version__, "status": "completed",
        "message": f"quasistatic path to a fed length of {path.fed:.6g} m",
        "parameters": problem.as_dict(), "derived": problem.derived.as_dict(),
        "stats": {"simulated_seconds": path.fed / v0, "wall_seconds": wall,
                  "steps": len(frames.fed), "dt": problem.dt, "n_particles": len(path.pos),
                  "fed_length": path.fed, "newton_iterations": path.newton,
                  "max_bending_angle_deg": float(np.degrees(np.abs(
                      turning_angles(path.pos)).max(initial=0.0)))},
        "energy": _budget(path),
        "folds": {"touchdowns": len(tds), "touchdown_times": [f / v0 for f, _, _ in tds],
                  "touchdown_particles": [i for _, i, _ in tds]},
        "quasistatic": _report(path, fold),
    }


def follow_problem(problem: Problem, *, settle_lc: float | None = None,
                   steps_per_particle: int = qpath.STEPS_PER_PARTICLE
                   ) -> tuple[qpath.Path, qpath.Frames, dict[str, Any]]:
    """The path of ``problem`` to its fed length, or to ``settle_lc`` l_c past the first
    fold's closing touchdown if that comes first (steps of a0 / ``steps_per_particle`` in
    fed length): the path, its frames, its first fold."""
    from .fold import touchdowns

    refuse_unsupported(problem)
    l_c = problem.derived.gravitobending_length
    path = qpath.start(problem)
    fed_total = _fed_total(problem)

    def settled(p: qpath.Path) -> bool:
        tds = touchdowns(p.landings, p.chain.a0, l_c)
        return bool(tds) and p.fed >= tds[0][0] + settle_lc * l_c

    frames = qpath.follow(path, fed_total, every=fed_total / problem.run.frames,
                          stop=settled if settle_lc is not None else None,
                          steps_per_particle=steps_per_particle)
    return path, frames, first_fold(frames, path.landings, path.chain.a0, l_c)


def simulate_static(problem: Problem, out: Path | str | None = None, *,
                    analyse: Callable[[Path | None, Any, dict], dict] | None = None
                    ) -> tuple[dict[str, Any], io.MemoryFrames | None, np.ndarray]:
    """Follow the quasistatic path of ``problem``; write the run's files to ``out`` (if
    given).  Returns the summary, without ``out`` the frames in memory, and the final
    positions."""
    from ..simulation import _open_outputs
    from .fold import touchdowns

    out = Path(out) if out is not None else None
    start = _time.monotonic()
    path, frames, fold = follow_problem(problem)
    wall = _time.monotonic() - start
    tds = touchdowns(path.landings, path.chain.a0, problem.derived.gravitobending_length)
    summary = _summary(problem, path, frames, wall, tds, fold)
    v0 = problem.feed.speed
    t_td = np.array([f / v0 for f, _, _ in tds])
    i_td = np.array([i for _, i, _ in tds], dtype=np.int64)
    if out is not None:
        sink, _, _ = _open_outputs(problem, out, False, max(len(p) for p in frames.pos),
                                   json.dumps(problem.as_dict()))
    else:
        sink = io.MemoryFrames()
        sink.removed = np.zeros((0, 4))
    _write_frames(sink, frames, path.chain, v0)
    sink.set_touchdowns(t_td, i_td)
    sink.close()
    if analyse is not None:
        summary.update(analyse(out, None if out is not None else sink, summary))
    if out is not None:
        io.write_json_atomic(out / io.SUMMARY, summary)
    return summary, (sink if out is None else None), path.pos
