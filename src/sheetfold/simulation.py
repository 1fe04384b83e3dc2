"""Running a simulation: one entry for a fed sheet, one for a general chain.

* :func:`simulate` runs a :class:`~sheetfold.params.Problem` (the paper's set-up), writing
  ``trajectory.h5``, ``summary.json`` and checkpoints to ``out`` if given.
* :func:`integrate` runs any :class:`~sheetfold.chain.Chain` for a duration, frames in memory.

Both return a :class:`Result`.  The compiled kernel runs between output frames (in calls
of ~0.2 s, so that signals are seen); Python checks stability, writes the frame, updates
the progress bar and checkpoints.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import threading
import time as _time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from . import __version__, energy, feeding, io
from . import state as st
from .belt import carrier_for
from .chain import Chain
from .integrators import METHODS
from .forces import self_contact
from .forces.air import Air
from .forces.contact import Ground
from .interrupts import STOP_SIGNALS
from .model import Model, Setup, build
from .timestep import STATIC_METHOD
from .params import (FREE_CHAIN_FEED, MAX_BENDING_ANGLE, Numerics, ParameterError, Problem,
                     Sheet, derive)

#: A run stops as unstable if |strain| exceeds this anywhere (paper sheets strain < 1e-3).
MAX_STRAIN = 0.5
#: ... or if kinetic + elastic energy exceeds this multiple of all the energy put in.
RUNAWAY_FACTOR = 10.0


class UnstableRunError(RuntimeError):
    """The run went unstable; ``result`` holds what was computed up to then."""

    def __init__(self, message: str, result: "Result"):
        super().__init__(message)
        self.result = result


@dataclass
class Result:
    status: str  #: "completed", "interrupted" or "unstable"
    message: str
    state: st.State
    constants: np.record  #: the integrators' constants (:class:`state.Constants`)
    model: Model  #: the forces and their constants
    frames: io.MemoryFrames | None
    summary: dict[str, Any]
    out: Path | None = None
    #: the sheet a belt carried out of the computation: rows (global index, time, x, y)
    removed: np.ndarray | None = None

    @property
    def positions(self) -> np.ndarray:
        """Final positions (n, 2)."""
        return self.state.pos[: self.state.n].copy()

    @property
    def velocities(self) -> np.ndarray:
        return self.state.vel[: self.state.n].copy()

    @property
    def time(self) -> float:
        return self.state.time


@dataclass
class _Clock:
    """Step bookkeeping: frames every ``per_frame`` steps up to ``total`` steps."""

    total: int
    per_frame: int
    frames_written: int = 0
    particle_steps: float = 0.0
    wall: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def _check(s: st.State, c: np.record, model: Model, e: dict[str, float],
           stored0: float) -> str | None:
    """A message if the state has gone unstable, else None."""
    n = s.n
    pos, vel = s.pos[:n], s.vel[:n]
    dt = c.dt
    if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
        return (f"non-finite positions or velocities at t = {s.time:.6g} s: the explicit step "
                f"dt = {dt:.3g} s is unstable here; lower numerics.dt or use dt = \"auto\"")
    strain = np.abs(np.linalg.norm(np.diff(pos, axis=0), axis=1) / c.a0 - 1.0)
    if len(strain) and strain.max() > MAX_STRAIN:
        j = int(strain.argmax())
        return (f"runaway strain {strain[j]:.3g} at segment {j}, t = {s.time:.6g} s: likely a "
                f"time step too large for the contact or axial stiffness (dt = {dt:.3g} s) or "
                "a violent start; lower numerics.dt, or use start = \"ramp\"")
    active = e["kinetic"] + e["axial"] + e["bending"] + e["contact"]
    # what could have become kinetic or elastic: the start, the input, the height lost
    energy_in = stored0 + max(e["input_total"], 0.0) - e["gravitational"]
    # floor: the elastic energy of a 1e-6 strain in one segment, so round-off in a system
    # at rest never reads as a runaway
    floor = 1e-12 * 0.25 * model.mode("along", "anywhere")[0] * c.a0 ** 2  # k_a a0^2
    if active > RUNAWAY_FACTOR * max(energy_in, floor):
        return (f"runaway energy at t = {s.time:.6g} s: kinetic + elastic energy "
                f"{active:.3g} J exceeds {RUNAWAY_FACTOR:g} x the energy put in ({energy_in:.3g} J); "
                "the integration is unstable: lower numerics.dt")
    return None


#: A compiled kernel call is sized to last about this long: signals are only seen
#: between calls, so this bounds how long SIGTERM / SIGINT / SIGHUP wait.
MAX_CALL_SECONDS = 0.2
_FIRST_CALL_STEPS = 16  # before any timing is known


class _StopRequest:
    """The signal that asked the run to stop (set by the handlers of :func:`stop_on_signals`)."""

    signum: int | None = None


_STOP = _StopRequest()


@contextlib.contextmanager
def stop_on_signals(signums: tuple[int, ...] = STOP_SIGNALS) -> Iterator[_StopRequest]:
    """While active, SIGINT, SIGTERM and SIGHUP stop a run like Ctrl-C does (a checkpoint,
    the summary with status "interrupted", outputs closed) instead of killing it.

    The handler only records the signal; the run looks at it between kernel calls, so the
    I/O is never cut half-way.  Yields the request (``.signum``: the signal seen, if any).
    Only the main thread may install handlers; elsewhere this does nothing.  A signal
    ignored when the run starts stays ignored (``nohup`` means it: SIGHUP must not stop
    the run; a background job's SIGINT).
    """
    if threading.current_thread() is not threading.main_thread():
        yield _STOP
        return

    def handler(signum, frame):
        _STOP.signum = signum

    _STOP.signum = None
    old = {sig: signal.signal(sig, handler) for sig in signums
           if signal.getsignal(sig) is not signal.SIG_IGN}
    try:
        yield _STOP
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        _STOP.signum = None  # a later run in this process starts afresh


def _interrupted(s: st.State) -> tuple[st.State, str, str]:
    how = f"{signal.Signals(_STOP.signum).name} received" if _STOP.signum else "interrupted"
    return s, "interrupted", f"{how} at t = {s.time:.6g} s; resume with --resume"


def _drive(s: st.State, c: np.record, model: Model, method, clock: _Clock, sink,
           stored0: float,
           progress=None, on_frame: Callable[[st.State], None] | None = None,
           stop: Callable[[st.State], str | None] | None = None,
           checkpoint: Callable[[st.State, _Clock], None] | None = None,
           checkpoint_seconds: float = math.inf,
           carrier: Callable[[st.State, np.record, Model], int] | None = None,
           ) -> tuple[st.State, str, str]:
    """Advance to ``clock.total`` steps writing frames; returns (state, status, message).
    ``carrier``: takes the sheet a belt carried far away out, before each frame (at fixed
    steps, so that results do not depend on the kernel calls' wall-time pieces).

    Between frames the kernel is called in pieces of about :data:`MAX_CALL_SECONDS` (the
    step count per call follows the measured time per step), so a stop request is seen
    quickly; the kernels are deterministic and resumable, so the pieces do not change
    the result.
    """
    method.advance(s, c, model, 0)  # compile (or load from cache) outside the timed loop
    last_ckpt = _time.perf_counter()
    per_call = _FIRST_CALL_STEPS
    try:
        while int(s.counts[st.C_STEPS]) < clock.total:
            start = _time.perf_counter()
            target = min(clock.total, clock.frames_written * clock.per_frame)
            while int(s.counts[st.C_STEPS]) < target:
                if _STOP.signum is not None:
                    clock.wall += _time.perf_counter() - start
                    return _interrupted(s)
                steps0, n0 = int(s.counts[st.C_STEPS]), s.n - int(s.counts[st.C_ASLEEP])
                t0 = _time.perf_counter()
                if method.advance(s, c, model, min(target - steps0, per_call)) == st.FULL:
                    s = s.grown(2 * len(s.pos))
                elif int(s.counts[st.C_STEPS]) == steps0:
                    raise RuntimeError(f"method {method.name!r} made no progress")
                done = int(s.counts[st.C_STEPS]) - steps0
                if done:  # at most 4x more per call, so one slow stretch cannot run long
                    took = max(_time.perf_counter() - t0, 1e-9)
                    per_call = max(1, min(4 * per_call, int(MAX_CALL_SECONDS * done / took)))
                # particles the kernel moved (asleep ones cost nothing)
                awake = s.n - int(s.counts[st.C_ASLEEP])
                clock.particle_steps += done * 0.5 * (n0 + awake)
                self_contact.track(clock.extra, model.constants(self_contact), s.pos, s.n)
                sink.commit_due()
            if carrier is not None:
                carrier(s, c, model)
            clock.wall += _time.perf_counter() - start
            e = energy.budget(s, model, stored0)
            msg = _check(s, c, model, e, stored0)
            if msg is not None:
                return s, "unstable", msg
            # a belt run's frames say how many particles were carried off before them (the
            # fold analysis indexes them globally: sheetfold.analysis.runs)
            removed = {} if carrier is None else {"particles_removed": float(s.counts[st.C_REMOVED])}
            sink.append(s.time, s.pos[: s.n], s.vel[: s.n], {**e, **removed})
            clock.frames_written += 1
            if on_frame is not None:
                on_frame(s)
            if progress is not None:
                progress(s, clock)
            reason = stop(s) if stop is not None else None
            if reason is not None:
                return s, "completed", reason
            now = _time.perf_counter()
            if checkpoint is not None and (now - last_ckpt > checkpoint_seconds):
                sink.flush()
                checkpoint(s, clock)
                last_ckpt = now
    except KeyboardInterrupt:
        return _interrupted(s)
    return s, "completed", "completed"


def _stats(s: st.State, c: np.record, clock: _Clock) -> dict[str, Any]:
    steps = int(s.counts[st.C_STEPS])
    ns = 1e9 * clock.wall / clock.particle_steps if clock.particle_steps else math.nan
    return {
        "simulated_seconds": s.time,
        "wall_seconds": clock.wall,
        "particle_steps": clock.particle_steps,
        "ns_per_particle_step": ns,
        "wall_seconds_per_simulated_second": clock.wall / s.time if s.time > 0 else math.nan,
        "steps": steps,
        "dt": float(c.dt),
        "n_particles": s.n,
        "particles_inserted": int(s.counts[st.C_INSERTED]),
        "particles_asleep": int(s.counts[st.C_ASLEEP]),
        "particles_removed": int(s.counts[st.C_REMOVED]),  # carried off by a belt
        "fed_length": float(s.acc[st.A_FED]),
        "max_bending_angle_deg": math.degrees(float(s.acc[st.A_MAX_ANGLE])),
        **clock.extra,  # self-contact: min_self_gap, self_crossings
    }


def prepare_chain(chain: Chain, sheet: Sheet, numerics: Numerics | None = None, *,
                  ground: bool = False, gravity: bool = False, gravity_angle: float = 0.0,
                  dt: float | None = None, air: Air | None = None,
                  surface: Ground | None = None, extra_forces: tuple = (),
                  ) -> tuple[st.State, np.record, Model, Numerics]:
    """A general chain's state, the integrators' constants and the model, for ``dt`` (None:
    the method's auto rule); the dt is checked against the method's limit.
    ``surface``: the ground's contact and friction (the [ground] section; default Ground()).
    ``extra_forces``: force modules defined outside the package (:func:`model.build`)."""
    numerics = replace(numerics or Numerics(), spacing=chain.spacing, spacing_lc=None,
                       n_particles=None)
    surface = surface or Ground()
    d = derive(sheet, FREE_CHAIN_FEED, numerics, ground=ground, surface=surface)
    if numerics.method == STATIC_METHOD:
        raise ParameterError("numerics.method", numerics.method, "a time integrator",
                             "the quasistatic method follows fed sheets only (sheetfold run)")
    method = METHODS[numerics.method]
    if dt is None:
        dt = numerics.dt or method.auto_dt(d)
    limit, why = method.max_dt(d)
    if dt > limit:
        raise ParameterError("numerics.dt", dt, f"<= {limit:.4g} s", why)
    lam = numerics.numerical_damping or min(numerics.numerical_damping_rate * dt, 0.5)
    model = build(Setup(sheet, numerics, chain.spacing, ground=ground, gravity=gravity,
                        gravity_angle=gravity_angle, air=air or Air(), surface=surface),
                  extra_forces)
    c = st.Constants.chain(chain.spacing, model.mass, dt, lam, _chain_belt_speed(surface))
    s = st.State.allocate(chain.positions, chain.velocities, chain.flags(),
                          ledger_size=len(model.ledger), history_rows=model.history_rows)
    return s, c, model, numerics


def _chain_belt_speed(surface: Ground) -> float:
    """A chain's belt speed: in m/s only (a chain has no feed speed to scale U / V0 by)."""
    if surface.belt_ratio is not None:
        raise ParameterError("ground.belt_ratio", surface.belt_ratio, "absent for a chain",
                             "a chain is not fed: give ground.belt_speed in m/s")
    return surface.belt_speed


def integrate(chain: Chain, sheet: Sheet, numerics: Numerics | None = None, *,
              duration: float, frames: int = 100, ground: bool = False, gravity: bool = False,
              gravity_angle: float = 0.0, dt: float | None = None, air: Air | None = None,
              surface: Ground | None = None, extra_forces: tuple = (),
              on_frame: Callable[[st.State], None] | None = None,
             start_shape: tuple[np.ndarray, np.ndarray] | None = None) -> Result:
    """Integrate a general chain for ``duration`` seconds, keeping ``frames`` frames in memory.

    ``on_frame(state)`` is called after each frame and may change held particles'
    velocities (a prescribed path, piecewise constant between frames).  ``air``: still air
    around the chain (default: none); ``extra_forces``: force modules defined outside the
    package (docs/architecture.md).  ``surface``: the ground, its friction and its belt
    (``Ground(belt_speed=U)``: the ground moves along x at U from t = 0).
    """
    s, c, model, numerics = prepare_chain(chain, sheet, numerics, ground=ground,
                                          gravity=gravity, gravity_angle=gravity_angle,
                                          dt=dt, air=air, surface=surface,
                                          extra_forces=extra_forces)
    method = METHODS[numerics.method]
    dt = c.dt
    total = max(1, int(round(duration / dt)))
    clock = _Clock(total=total, per_frame=max(1, math.ceil(total / frames)))
    sink = io.MemoryFrames()
    stored0 = sum(energy.stored(s, model).values())
    sink.append(0.0, s.pos[: s.n], s.vel[: s.n], energy.budget(s, model, stored0))
    clock.frames_written = 1
    s, status, msg = _drive(s, c, model, method, clock, sink, stored0, on_frame=on_frame)
    summary = {"stats": _stats(s, c, clock), "energy": energy.budget(s, model, stored0),
               "status": status, "message": msg}
    result = Result(status, msg, s, c, model, sink, summary)
    if status == "unstable":
        raise UnstableRunError(msg, result)
    return result


def _touchdowns(s: st.State) -> tuple[np.ndarray, np.ndarray]:
    k = min(int(s.counts[st.C_TOUCHDOWNS]), len(s.events))
    return s.events[:k, 0].copy(), s.events[:k, 1].astype(np.int64)


def simulate(problem: Problem, out: Path | str | None = None, *, progress: bool = False,
             resume: bool = False,
             analyse: Callable[[Path | None, io.MemoryFrames | None, dict], dict] | None = None,
             on_frame: Callable[[st.State], None] | None = None,
             start_shape: tuple[np.ndarray, np.ndarray] | None = None) -> Result:
    """Run the fed-sheet problem, writing trajectory, summary, checkpoints to ``out`` (method
    quasistatic: :mod:`.statics.run`). ``resume``: from ``out/checkpoint.npz``, the same as
    an uninterrupted run; ``analyse(out, frames, summary)``: entries for the summary;
    ``on_frame(state)``: per frame; ``start_shape``: (positions, velocities) instead of the
    hanging sheet (:func:`.feeding.initial_state`; not in the config, not quasistatic)."""
    if problem.numerics.method == STATIC_METHOD:
        return _static_result(problem, out, analyse)
    method = METHODS[problem.numerics.method]
    out = Path(out) if out is not None else None
    if sleeping_off(problem):
        warnings.warn(sleeping_off(problem), stacklevel=2)
    s, c, model = feeding.initial_state(problem, start_shape)
    stored0 = sum(energy.stored(s, model).values())
    run = problem.run
    t_end = (run.duration if run.duration is not None
             else feeding.duration_for_fed_length(problem, run.fed_length))
    total = max(1, int(math.ceil(t_end / problem.dt - 1e-9)))
    clock = _Clock(total=total, per_frame=max(1, math.ceil(total / run.frames)))
    config_json = json.dumps(problem.as_dict())

    if out is not None:
        sink, resuming, ck = _open_outputs(problem, out, resume, len(s.pos), config_json)
        if resuming:
            s, stored0 = _resumed(ck, model, clock)
    else:
        resuming = False
        sink = io.MemoryFrames()

    def checkpoint(state: st.State, c: _Clock) -> None:
        if out is None:
            return
        t, i = _touchdowns(state)
        sink.set_touchdowns(t, i)
        sink.flush()
        io.write_checkpoint(out / io.CHECKPOINT, {
            **state.to_arrays(model.ledger_names), "config": np.array(config_json),
            "stored0": np.array(stored0),
            "frames_written": np.array(c.frames_written),
            "particle_steps": np.array(c.particle_steps), "wall": np.array(c.wall)})

    if not resuming:
        sink.append(0.0, s.pos[: s.n], s.vel[: s.n], energy.budget(s, model, stored0))
        clock.frames_written = 1

    carrier = carrier_for(problem, out)
    bar = _progress_bar(problem, clock, t_end) if progress else None
    stop = _steady_stop(problem, out if resuming else None) if run.until == "steady" else None
    try:
        s, status, msg = _drive(s, c, model, method, clock, sink, stored0,
                                progress=bar.update if bar else None, on_frame=on_frame,
                                stop=stop,
                                checkpoint=checkpoint if out is not None else None,
                                checkpoint_seconds=run.checkpoint_seconds,
                                carrier=carrier)
    finally:
        if bar is not None:
            bar.close()
    sink.set_touchdowns(*_touchdowns(s))
    summary = _summary(problem, s, c, model, clock, status, msg, stored0)
    if out is not None:
        # the final trajectory first, then the checkpoint (the trajectory must never hold
        # fewer frames than the checkpoint); the checkpoint's own flush is then a no-op
        sink.close()
        checkpoint(s, clock)  # the last frame's state: --resume continues from here
        if analyse is not None:
            summary.update(analyse(out, None, summary))
        io.write_json_atomic(out / io.SUMMARY, summary)
    elif analyse is not None:
        sink.removed = carrier.removed() if carrier is not None else np.zeros((0, 4))
        summary.update(analyse(None, sink, summary))
    result = Result(status, msg, s, c, model, sink if out is None else None, summary, out,
                    carrier.removed() if carrier is not None else None)
    if status == "unstable":
        raise UnstableRunError(msg, result)
    return result


def _static_result(problem: Problem, out: Path | str | None, analyse) -> Result:
    """A ``quasistatic`` run (:mod:`.statics.run`): its final state as a Result's."""
    from .statics.run import simulate_static

    summary, frames, pos = simulate_static(problem, out, analyse=analyse)
    _, c, model = feeding.initial_state(problem)
    s = st.State.allocate(pos, np.zeros_like(pos), np.zeros(len(pos), dtype=np.uint8),
                          len(pos), ledger_size=len(model.ledger),
                          history_rows=model.history_rows)
    return Result("completed", summary["message"], s, c, model, frames, summary,
                  Path(out) if out is not None else None)


def _resumed(ck, model: Model, clock: _Clock) -> tuple[st.State, float]:
    """The state and initial stored energy a checkpoint holds; its counters into ``clock``."""
    clock.frames_written = int(ck["frames_written"])
    clock.particle_steps = float(ck["particle_steps"])
    clock.wall = float(ck["wall"])
    return st.State.from_arrays(ck, model.ledger_names, model.history_rows), float(ck["stored0"])


def _summary(problem: Problem, s: st.State, c: np.record, model: Model, clock: _Clock,
             status: str, msg: str, stored0: float) -> dict[str, Any]:
    """``summary.json`` of a fed-sheet run (before the fold analysis adds its entries)."""
    t, i = _touchdowns(s)
    summary = {
        "sheetfold_version": __version__,
        "status": status,
        "message": msg,
        **({"signal": signal.Signals(_STOP.signum).name}
           if status == "interrupted" and _STOP.signum else {}),
        "parameters": problem.as_dict(),
        "derived": problem.derived.as_dict(),
        "stats": _stats(s, c, clock),
        "energy": energy.budget(s, model, stored0),
        "folds": {"touchdowns": int(s.counts[st.C_TOUCHDOWNS]),
                  "touchdown_times": t.tolist(), "touchdown_particles": i.tolist()},
    }
    if problem.sheet.rheology != "kelvin-voigt":
        summary["long_term_gravitobending_length"] = long_term_length(problem.sheet)
    notes = [sleeping_off(problem)] if sleeping_off(problem) else []
    if summary["stats"]["max_bending_angle_deg"] > math.degrees(MAX_BENDING_ANGLE):
        notes.append(
            f"the bending angle reached {summary['stats']['max_bending_angle_deg']:.1f} deg, "
            "above the 30-degree rule: refine numerics.spacing_lc")
    if notes:
        summary["warnings"] = notes
    return summary


def long_term_length(sheet: Sheet) -> float:
    """l_c of the long-term modulus, (E_inf I / (rho h w g))^(1/3) (0 for a Maxwell sheet)."""
    from .forces.rheology import equilibrium_modulus

    return sheet.gravitobending_length * (equilibrium_modulus(sheet)
                                          / sheet.youngs_modulus) ** (1.0 / 3.0)


def sleeping_off(problem: Problem) -> str | None:
    """Why sleeping is off for this run although asked for (a viscoelastic sheet), or
    None.  (With self-contact it is on: the frozen sheet is kept out of the awake sheet's
    reach, integrators/sleeping.py.)"""
    if problem.numerics.sleeping and problem.sheet.rheology != "kelvin-voigt":
        return (f"numerics.sleeping is off for rheology = {problem.sheet.rheology!r}: a sheet "
                "at rest keeps relaxing, so it is integrated throughout (docs/rheology.md)")
    return None


#: what a checkpoint must hold for :func:`simulate` to resume from it
_CHECKPOINT_KEYS = ("pos", "vel", "flags", "acc", "counts", "events", "capacity", "config",
                    "stored0", "frames_written", "particle_steps", "wall")


def _open_outputs(problem: Problem, out: Path, resume: bool, capacity: int,
                  config_json: str) -> tuple[io.TrajectoryWriter, bool, dict | None]:
    """Check and open the run folder: (trajectory writer, resuming?, checkpoint arrays).

    Nothing has run yet, so a folder that cannot be written is bad input
    (:class:`ParameterError`, exit 2), as is an unusable checkpoint
    (:class:`io.CheckpointError`).
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ParameterError("--out", str(out), "a folder that can be created",
                             f"{e.strerror or e}: {e.filename or out}") from None
    if not out.is_dir():
        raise ParameterError("--out", str(out), "a folder", "it is a file")
    resuming = resume and io.has_checkpoint(out)
    if resume and not resuming and (out / io.SUMMARY).exists():
        try:
            prev = json.loads((out / io.SUMMARY).read_text())
        except (OSError, ValueError):
            prev = {}  # unreadable: not known to be completed, so run it
        if prev.get("status") == "completed":
            raise ParameterError("--resume", str(out), "a run that has not completed",
                                 "it already completed")
    ck = None
    if resuming:
        ck = io.read_checkpoint(out / io.CHECKPOINT, _CHECKPOINT_KEYS)
        if str(ck["config"]) != config_json:
            raise ParameterError("--resume", str(out), "a run of the same configuration",
                                 "the checkpoint was made with different parameters")
    try:
        # config.json first: any other file in the folder is then known to be of this run
        io.write_json_atomic(out / io.CONFIG, problem.as_dict())
        if not resuming:
            # a fresh run: an old checkpoint or summary is not of it (and would later be
            # taken for this run's)
            io.remove_files(out, (io.CHECKPOINT, io.CHECKPOINT_PREV, io.SUMMARY))
        sink = io.TrajectoryWriter(out / io.TRAJECTORY, capacity, resume=resuming, attrs={
            "sheetfold_version": __version__, "config": config_json,
            "spacing": problem.numerics.spacing, "dt": problem.dt,
            "gravitobending_length": problem.derived.gravitobending_length})
        if resuming:
            frames = int(ck["frames_written"])
            if len(sink) < frames:
                raise io.CheckpointError(
                    f"{out / io.TRAJECTORY} holds {len(sink)} frames, the checkpoint expects "
                    f"{frames}: start the run again with --force")
            sink.truncate(frames)
            sink.flush()  # on disk too: a steady-state stop replays the frames from there
    except io.OutputError as e:
        raise ParameterError("--out", str(out), "a writable folder", str(e)) from None
    return sink, resuming, ck


def _steady_stop(problem: Problem, replay: Path | None) -> Callable[[st.State], str | None]:
    """A stop test for ``until = "steady"``: the fold tracker fed each frame.

    On a resumed run the frames already written are replayed into it first.
    """
    from .analysis.folds import FoldTracker
    from .analysis.pile import contact_distance

    # with self-contact the tracker finds the touchdowns on the pile from the frames
    tracker = FoldTracker(problem.numerics.spacing, problem.derived.gravitobending_length,
                          pile=contact_distance(problem.as_dict()))
    k = problem.run.steady_folds
    if replay is not None and (replay / io.TRAJECTORY).exists():
        traj = io.Trajectory(replay)
        for t, pos in traj.frames():
            tracker.update(t, pos, traj.touchdown_time, traj.touchdown_index)

    def stop(s: st.State) -> str | None:
        times, index = _touchdowns(s)
        tracker.update(s.time, s.pos[: s.n], times, index)
        if tracker.steady_reached(k=k):
            return f"steady: {k} successive folds agree (t = {s.time:.4g} s)"
        return None

    return stop


class _progress_bar:
    """tqdm over simulated time with touchdowns so far and the simulation speed."""

    def __init__(self, problem: Problem, clock: _Clock, t_end: float):
        from tqdm import tqdm

        self.bar = tqdm(total=round(t_end, 6), unit="s(sim)", dynamic_ncols=True, mininterval=1.0,
                        bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]")
        self.shown = 0.0

    def update(self, s: st.State, clock: _Clock) -> None:
        rate = clock.wall / s.time if s.time > 0 else 0.0
        self.bar.set_postfix_str(f"touchdowns={int(s.counts[st.C_TOUCHDOWNS])}, "
                                 f"n={s.n}, {rate:.3g} wall s/sim s", refresh=False)
        now = min(s.time, self.bar.total)  # the last step may pass t_end by < dt
        self.bar.update(round(now - self.shown, 6))
        self.shown = now

    def close(self) -> None:
        self.bar.close()
