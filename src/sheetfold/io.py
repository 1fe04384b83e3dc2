"""Output files: the trajectory (HDF5, written frame by frame), summaries and checkpoints.

``trajectory.h5`` layout (all SI):

* attrs: ``sheetfold_version``, ``config`` (the resolved run as JSON), ``spacing``,
  ``dt``, ``gravitobending_length``
* ``time`` (F,), ``n`` (F,) particle count per frame
* ``positions``, ``velocities`` (F, capacity, 2): rows beyond ``n[f]`` are NaN
* ``energy/<name>`` (F,): stored terms, ledger, totals and the budget residual
* ``touchdowns/time``, ``touchdowns/index``: rewritten at each flush

Frames are flushed as they are written, so a killed run leaves a readable file; JSON and
checkpoints are written to a temporary file and renamed, so they are never half-written.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import h5py
import numpy as np

TRAJECTORY = "trajectory.h5"
SUMMARY = "summary.json"
CHECKPOINT = "checkpoint.npz"
CONFIG = "config.json"


def write_json_atomic(path: Path, data: Any) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2, default=_jsonable)
        f.write("\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _jsonable(x: Any) -> Any:
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x)}")


def write_checkpoint(path: Path, arrays: dict[str, np.ndarray]) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "wb") as f:
        np.savez(f, **arrays)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def read_checkpoint(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


class MemoryFrames:
    """Frames kept in memory (the general chain API and tests)."""

    def __init__(self) -> None:
        self.time: list[float] = []
        self.positions: list[np.ndarray] = []
        self.velocities: list[np.ndarray] = []
        self.energy: dict[str, list[float]] = {}

    def append(self, t: float, pos: np.ndarray, vel: np.ndarray, energy: dict[str, float]) -> None:
        self.time.append(t)
        self.positions.append(pos.copy())
        self.velocities.append(vel.copy())
        for k, v in energy.items():
            self.energy.setdefault(k, []).append(v)

    def __len__(self) -> int:
        return len(self.time)

    def truncate(self, k: int) -> None:
        del self.time[k:], self.positions[k:], self.velocities[k:]
        for v in self.energy.values():
            del v[k:]

    def set_touchdowns(self, times: np.ndarray, index: np.ndarray) -> None:
        self.touchdown_time, self.touchdown_index = times, index

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass


class TrajectoryWriter:
    """Appends frames to ``trajectory.h5``; reopens an existing file to resume."""

    def __init__(self, path: Path, capacity: int, attrs: dict[str, Any] | None = None,
                 resume: bool = False):
        self.path = Path(path)
        self.capacity = capacity
        if resume and self.path.exists():
            self.f = h5py.File(self.path, "a")
        else:
            self.f = h5py.File(self.path, "w")
            for k, v in (attrs or {}).items():
                self.f.attrs[k] = v
            self.f.create_dataset("time", (0,), maxshape=(None,), dtype="f8", chunks=(256,))
            self.f.create_dataset("n", (0,), maxshape=(None,), dtype="i8", chunks=(256,))
            for name in ("positions", "velocities"):
                self.f.create_dataset(name, (0, capacity, 2), maxshape=(None, None, 2),
                                      dtype="f8", chunks=(1, min(capacity, 4096), 2),
                                      compression="gzip", compression_opts=1, fillvalue=np.nan)
            self.f.create_group("energy")
            self.f.create_group("touchdowns")
        self.capacity = self.f["positions"].shape[1]

    def __len__(self) -> int:
        return int(self.f["time"].shape[0])

    def append(self, t: float, pos: np.ndarray, vel: np.ndarray, energy: dict[str, float]) -> None:
        k = len(self)
        n = len(pos)
        if n > self.capacity:
            self.capacity = n
            for name in ("positions", "velocities"):
                self.f[name].resize(n, axis=1)
        for name in ("time", "n", "positions", "velocities"):
            self.f[name].resize(k + 1, axis=0)
        self.f["time"][k] = t
        self.f["n"][k] = n
        self.f["positions"][k, :n] = pos
        self.f["velocities"][k, :n] = vel
        eg = self.f["energy"]
        for name, value in energy.items():
            if name not in eg:
                eg.create_dataset(name, (0,), maxshape=(None,), dtype="f8", chunks=(256,))
            eg[name].resize(k + 1, axis=0)
            eg[name][k] = value

    def truncate(self, k: int) -> None:
        """Drop frames from index k on (resuming from a checkpoint taken at frame k-1)."""
        for name in ("time", "n", "positions", "velocities"):
            self.f[name].resize(k, axis=0)
        for ds in self.f["energy"].values():
            ds.resize(k, axis=0)

    def set_touchdowns(self, times: np.ndarray, index: np.ndarray) -> None:
        g = self.f["touchdowns"]
        for name, data in (("time", times), ("index", index)):
            if name in g:
                del g[name]
            g.create_dataset(name, data=data)

    def flush(self) -> None:
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.flush()
            self.f.close()


def open_for_reading(path: Path) -> h5py.File:
    """Open a trajectory read-only without HDF5's file lock, so a running simulation's file
    can be looked at (plot, analyse) while it is written; the writer flushes whole frames."""
    return h5py.File(path, "r", locking=False)


class Trajectory:
    """Read access to a trajectory file: frames as arrays trimmed to their particle count."""

    def __init__(self, path: Path | str):
        path = Path(path)
        if path.is_dir():
            path = path / TRAJECTORY
        self.path = path
        with open_for_reading(path) as f:
            self.attrs = dict(f.attrs)
            self.time = f["time"][:]
            self.n = f["n"][:]
            self.energy = {k: v[:] for k, v in f["energy"].items()}
            g = f["touchdowns"]
            self.touchdown_time = g["time"][:] if "time" in g else np.zeros(0)
            self.touchdown_index = g["index"][:] if "index" in g else np.zeros(0, int)
        self.config = json.loads(self.attrs.get("config", "{}"))

    def __len__(self) -> int:
        return len(self.time)

    def positions(self, frame: int) -> np.ndarray:
        with open_for_reading(self.path) as f:
            return f["positions"][frame, : self.n[frame]]

    def velocities(self, frame: int) -> np.ndarray:
        with open_for_reading(self.path) as f:
            return f["velocities"][frame, : self.n[frame]]

    def frames(self, which: list[int] | None = None):
        """Yield (time, positions) for the given frames (all by default)."""
        which = range(len(self)) if which is None else which
        with open_for_reading(self.path) as f:
            ds = f["positions"]
            for k in which:
                yield self.time[k], ds[k, : self.n[k]]
