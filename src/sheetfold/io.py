"""Output files: the trajectory (HDF5), summaries and checkpoints, all safe to kill.

``trajectory.h5`` layout (all SI):

* attrs: ``sheetfold_version``, ``config`` (the resolved run as JSON), ``spacing``,
  ``dt``, ``gravitobending_length``
* ``time`` (F,), ``n`` (F,) particle count per frame
* ``positions``, ``velocities`` (F, capacity, 2): rows beyond ``n[f]`` are NaN
* ``energy/<name>`` (F,): stored terms, ledger, totals and the budget residual
* ``touchdowns/time``, ``touchdowns/index``

Kill safety.  An HDF5 file being written is not consistent on disk (flushing does not
make it so, and a killed SWMR writer leaves the file flagged open), so no file that
users open is ever written in place:

* While a run goes, frames are collected in memory and, every :data:`COMMIT_SECONDS`
  of wall time, written as a *chunk*: a small HDF5 file in ``trajectory.frames/``,
  closed, then renamed into place.  ``trajectory.h5`` is then rewritten (to a temporary
  file, renamed over the old one) as a small file of HDF5 *virtual datasets* that map
  the chunks into the layout above, so plain ``h5py.File("trajectory.h5")`` reads every
  committed frame.  Chunks are merged as they accumulate (a chunk at most half the size
  of the one before it survives, so there are O(log frames) of them).
* When the run ends (completed, interrupted, unstable) the chunks are merged into one
  ordinary, self-contained ``trajectory.h5`` (gzip), again via a renamed temporary
  file, and the folder is removed.

A kill at any moment thus leaves a ``trajectory.h5`` that opens and holds every frame
committed before it (at most a couple of seconds of frames are lost).  JSON files and
checkpoints are likewise written to a temporary file and renamed.  Nothing is fsync'ed:
this protects against a killed process, not against a power cut.

Checkpoints (``checkpoint.npz``) carry a ``format_version`` and a ``sha256`` of their
arrays; the one before is kept as ``checkpoint.prev.npz`` and used, with a warning, when
the newer one fails its check.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
import time as _time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import h5py
import numpy as np

TRAJECTORY = "trajectory.h5"
FRAMES = "trajectory.frames"  #: the chunk folder of a running (or killed) run
SUMMARY = "summary.json"
CHECKPOINT = "checkpoint.npz"
CHECKPOINT_PREV = "checkpoint.prev.npz"  #: the checkpoint before the last one
CONFIG = "config.json"
#: every file a run writes in its folder (what ``--force`` replaces)
RUN_FILES = (TRAJECTORY, FRAMES, SUMMARY, CHECKPOINT, CHECKPOINT_PREV, CONFIG)

#: wall seconds between trajectory commits: a kill loses at most about this much
COMMIT_SECONDS = 2.0
#: 2: ``format_version`` and ``sha256`` entries; 1 (no version entry): before them
CHECKPOINT_FORMAT = 2


class OutputError(OSError):
    """Writing an output failed; the message names the path.  What was committed before
    stays readable."""

    def __init__(self, path: Path | str, err: OSError):
        self.path = Path(path)
        self.reason = err.strerror or str(err) or type(err).__name__
        super().__init__(err.errno, self.reason, str(path))

    def __str__(self) -> str:
        return f"could not write {self.path}: {self.reason}"


class CheckpointError(RuntimeError):
    """No checkpoint in a run folder can be used (missing, corrupt or of a newer format)."""


class CheckpointWarning(UserWarning):
    """The newest checkpoint was unusable and the one before it was used."""


@contextlib.contextmanager
def writing(path: Path | str) -> Iterator[None]:
    """Turn an OSError (h5py's too) while writing ``path`` into an :class:`OutputError`."""
    try:
        yield
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(path, e) from e


def _replace_atomic(path: Path, write) -> None:
    """``write(tmp_path)`` then rename over ``path``: readers see the old or the new file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_json_atomic(path: Path, data: Any) -> None:
    path = Path(path)

    def write(tmp: str) -> None:
        with open(tmp, "w") as f:
            json.dump(data, f, indent=2, default=_jsonable)
            f.write("\n")

    with writing(path):
        _replace_atomic(path, write)


def _jsonable(x: Any) -> Any:
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x)}")


# -- checkpoints ------------------------------------------------------------------------

def _digest(arrays: dict[str, np.ndarray]) -> str:
    """sha256 over every entry but ``sha256``: names, dtypes, shapes and bytes."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name == "sha256":
            continue
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_checkpoint(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``path`` (versioned, with a checksum); the previous one becomes
    ``checkpoint.prev.npz``.  ``path`` exists at every moment once written."""
    path = Path(path)
    arrays = {**arrays, "format_version": np.array(CHECKPOINT_FORMAT)}
    arrays["sha256"] = np.array(_digest(arrays))
    prev = path.with_name(CHECKPOINT_PREV)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    with writing(path):
        if path.exists():
            # the current one becomes the fallback: a hard link renamed into place, so
            # both names stay valid throughout (a copy where links are not supported)
            def keep(tmp: str) -> None:
                os.unlink(tmp)
                try:
                    os.link(path, tmp)
                except OSError:
                    shutil.copyfile(path, tmp)
            _replace_atomic(prev, keep)
        _replace_atomic(path, write)


def _read_verified(path: Path, required: tuple[str, ...]) -> dict[str, np.ndarray]:
    """One checkpoint's arrays, or CheckpointError saying what is wrong with it."""
    if not path.exists():
        raise CheckpointError("missing")
    try:
        with np.load(path) as z:
            a = {k: z[k] for k in z.files}
    except Exception as e:  # noqa: BLE001 - any unreadable file (zip, npy, pickle) is corrupt
        raise CheckpointError(f"unreadable ({type(e).__name__}: {e})") from e
    version = int(a["format_version"]) if "format_version" in a else 1
    if version > CHECKPOINT_FORMAT:
        raise CheckpointError(f"format_version {version} is newer than this sheetfold reads "
                              f"({CHECKPOINT_FORMAT}): upgrade sheetfold")
    if version >= 2 and ("sha256" not in a or str(a["sha256"]) != _digest(a)):
        raise CheckpointError("checksum mismatch (the file is corrupt)")
    missing = [k for k in required if k not in a]
    if missing:
        raise CheckpointError(f"lacks {', '.join(missing)}")
    return a


def read_checkpoint(path: Path, required: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The newest usable checkpoint: ``path``, else (with a :class:`CheckpointWarning`)
    the one before it; :class:`CheckpointError` naming both files if neither is usable.
    Checkpoints without ``format_version`` (format 1) are read without a checksum."""
    path = Path(path)
    prev = path.with_name(CHECKPOINT_PREV)
    try:
        return _read_verified(path, required)
    except CheckpointError as e:
        newest = e
    try:
        a = _read_verified(prev, required)
    except CheckpointError as e:
        raise CheckpointError(
            f"no usable checkpoint in {path.parent}: {path.name} is {newest}, {prev.name} "
            f"is {e}; start the run again with --force") from None
    if path.exists():
        warnings.warn(f"{path} is {newest}; resuming from the one before it, {prev}",
                      CheckpointWarning, stacklevel=2)
    return a


def has_checkpoint(folder: Path) -> bool:
    folder = Path(folder)
    return (folder / CHECKPOINT).exists() or (folder / CHECKPOINT_PREV).exists()


def remove_checkpoints(folder: Path) -> None:
    for name in (CHECKPOINT, CHECKPOINT_PREV):
        path = Path(folder) / name
        with writing(path):
            path.unlink(missing_ok=True)


# -- frames -----------------------------------------------------------------------------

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

    def commit_due(self) -> None:
        pass

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass

    def abandon(self) -> None:
        pass


@dataclass
class _Batch:
    """Frames as arrays: the unit of a chunk file (and of frames not yet committed)."""

    time: np.ndarray  # (k,)
    n: np.ndarray  # (k,)
    positions: np.ndarray  # (k, width, 2), NaN past n
    velocities: np.ndarray
    energy: dict[str, np.ndarray]  # name -> (k,)

    def __len__(self) -> int:
        return len(self.time)

    @property
    def width(self) -> int:
        return self.positions.shape[1]

    @classmethod
    def of_frames(cls, frames: list[tuple]) -> "_Batch":
        width = max(len(f[1]) for f in frames)
        pos = np.full((len(frames), width, 2), np.nan)
        vel = np.full((len(frames), width, 2), np.nan)
        for k, (_, p, v, _) in enumerate(frames):
            pos[k, : len(p)], vel[k, : len(v)] = p, v
        names = list(dict.fromkeys(name for f in frames for name in f[3]))
        return cls(np.array([f[0] for f in frames], float),
                   np.array([len(f[1]) for f in frames], np.int64), pos, vel,
                   {name: np.array([f[3].get(name, np.nan) for f in frames], float)
                    for name in names})

    @classmethod
    def concat(cls, batches: list["_Batch"]) -> "_Batch":
        width = max(b.width for b in batches)

        def wide(a: np.ndarray) -> np.ndarray:
            return np.pad(a, ((0, 0), (0, width - a.shape[1]), (0, 0)), constant_values=np.nan)

        names = list(dict.fromkeys(name for b in batches for name in b.energy))
        return cls(np.concatenate([b.time for b in batches]),
                   np.concatenate([b.n for b in batches]),
                   np.concatenate([wide(b.positions) for b in batches]),
                   np.concatenate([wide(b.velocities) for b in batches]),
                   {name: np.concatenate([b.energy.get(name, np.full(len(b), np.nan))
                                          for b in batches]) for name in names})

    def head(self, k: int) -> "_Batch":
        return _Batch(self.time[:k], self.n[:k], self.positions[:k], self.velocities[:k],
                      {name: v[:k] for name, v in self.energy.items()})

    @classmethod
    def read(cls, f: h5py.File) -> "_Batch":
        return cls(f["time"][:], f["n"][:], f["positions"][:], f["velocities"][:],
                   {name: ds[:] for name, ds in f["energy"].items()})

    def write(self, f: h5py.File) -> None:
        for name in ("time", "n", "positions", "velocities"):
            f.create_dataset(name, data=getattr(self, name))
        g = f.create_group("energy")
        for name, v in self.energy.items():
            g.create_dataset(name, data=v)


@dataclass
class _Chunk:
    name: str  # file name in the chunk folder
    start: int  # first frame
    frames: int
    width: int
    energy: tuple[str, ...]


class TrajectoryWriter:
    """Writes ``trajectory.h5`` so that a kill at any moment leaves it readable (see the
    module text); reopens an existing file to resume.

    ``append`` collects a frame; frames are committed every ``commit_seconds`` (by
    ``append`` or ``commit_due``, which the run calls between kernel calls), by ``flush``
    and by ``close``, which writes the final self-contained file.  Every write failure is
    raised as an :class:`OutputError` naming the path.
    """

    def __init__(self, path: Path, capacity: int, attrs: dict[str, Any] | None = None,
                 resume: bool = False, commit_seconds: float | None = None):
        self.path = Path(path)
        self.dir = self.path.parent / FRAMES
        self.capacity = capacity
        self.commit_seconds = COMMIT_SECONDS if commit_seconds is None else commit_seconds
        self._chunks: list[_Chunk] = []
        self._kept: set[str] = set()  # chunks the previous trajectory.h5 named
        self._pending: list[tuple] = []  # frames not yet committed
        self._base: _Batch | None = None  # frames read back on resume, not yet committed
        self._touchdowns = (np.zeros(0), np.zeros(0, np.int64))
        self._attrs = dict(attrs or {})
        self._closed = False
        with writing(self.dir):
            self.dir.mkdir(exist_ok=True)
            self._seq = 1 + max((int(p.name.split(".")[0]) for p in self.dir.glob("*.h5")
                                 if p.name.split(".")[0].isdigit()), default=0)
        if resume and self.path.exists():
            try:
                with open_for_reading(self.path) as f:
                    self._attrs = dict(f.attrs)
                    self._base = _Batch.read(f)
                    g = f["touchdowns"]
                    if "time" in g:
                        self._touchdowns = (g["time"][:], g["index"][:])
            except (OSError, KeyError) as e:
                raise CheckpointError(f"{self.path} cannot be read to resume ({e}): start "
                                      "the run again with --force") from e
            self.capacity = max(self.capacity, self._base.width)
        # trajectory.h5 exists from the start; a resumed file is rewritten at the first
        # commit (until then the old one, with its chunks, stays as it was)
        self._last_commit = -np.inf
        if self._base is None:
            self._write_index()

    def __len__(self) -> int:
        committed = sum(c.frames for c in self._chunks)
        return committed + (len(self._base) if self._base is not None else 0) + len(self._pending)

    def append(self, t: float, pos: np.ndarray, vel: np.ndarray, energy: dict[str, float]) -> None:
        self.capacity = max(self.capacity, len(pos))
        self._pending.append((float(t), pos.copy(), vel.copy(), dict(energy)))
        self.commit_due()

    def commit_due(self) -> None:
        """Commit the collected frames if ``commit_seconds`` have passed since the last."""
        if self._pending and _time.monotonic() - self._last_commit >= self.commit_seconds:
            self.flush()

    def truncate(self, k: int) -> None:
        """Drop frames from index k on (resuming from a checkpoint taken at frame k-1)."""
        everything = self._everything()
        if everything is not None and len(everything) > k:
            self._base, self._chunks, self._pending = everything.head(k), [], []

    def set_touchdowns(self, times: np.ndarray, index: np.ndarray) -> None:
        self._touchdowns = (np.asarray(times, float), np.asarray(index, np.int64))

    def flush(self) -> None:
        """Commit every frame collected: a new chunk file, then a new ``trajectory.h5``."""
        batches = ([self._base] if self._base is not None else []) + (
            [_Batch.of_frames(self._pending)] if self._pending else [])
        if batches:
            self._chunks.append(self._write_chunk(_Batch.concat(batches),
                                                  sum(c.frames for c in self._chunks)))
            self._base, self._pending = None, []
            self._merge()
        self._write_index()
        self._last_commit = _time.monotonic()

    def close(self) -> None:
        """Commit, then replace ``trajectory.h5`` by one self-contained file."""
        if self._closed:
            return
        self.flush()
        everything = self._everything()
        width = max(self.capacity, everything.width if everything is not None else 0)

        def write(tmp: str) -> None:
            with h5py.File(tmp, "w") as f:
                self._write_header(f)
                frames = len(everything) if everything is not None else 0
                f.create_dataset("time", data=everything.time if frames else np.zeros(0),
                                 maxshape=(None,), chunks=(256,))
                f.create_dataset("n", data=everything.n if frames else np.zeros(0, np.int64),
                                 maxshape=(None,), chunks=(256,))
                for name in ("positions", "velocities"):
                    ds = f.create_dataset(name, (frames, width, 2), maxshape=(None, None, 2),
                                          dtype="f8", chunks=(1, min(width, 4096) or 1, 2),
                                          compression="gzip", compression_opts=1,
                                          fillvalue=np.nan)
                    if frames:
                        data = getattr(everything, name)
                        ds[:, : data.shape[1]] = data
                eg = f["energy"]
                for name, v in (everything.energy.items() if frames else ()):
                    eg.create_dataset(name, data=v, maxshape=(None,), chunks=(256,))

        with writing(self.path):
            _replace_atomic(self.path, write)
        self._closed = True
        with contextlib.suppress(OSError):  # only leftovers: the file above is complete
            shutil.rmtree(self.dir)

    def abandon(self) -> None:
        """Stop writing (after a write failure): ``trajectory.h5`` stays as last committed."""
        self._closed = True

    # -- internals --------------------------------------------------------------------

    def _everything(self) -> _Batch | None:
        """All frames (committed, read back and collected) as one batch."""
        parts = []
        for c in self._chunks:
            with writing(self.dir / c.name), h5py.File(self.dir / c.name, "r") as f:
                parts.append(_Batch.read(f))
        if self._base is not None:
            parts.append(self._base)
        if self._pending:
            parts.append(_Batch.of_frames(self._pending))
        return _Batch.concat(parts) if parts else None

    def _write_chunk(self, batch: _Batch, start: int) -> _Chunk:
        name = f"{self._seq:06d}.h5"
        self._seq += 1
        path = self.dir / name

        def write(tmp: str) -> None:
            with h5py.File(tmp, "w") as f:
                batch.write(f)

        with writing(path):
            _replace_atomic(path, write)
        return _Chunk(name, start, len(batch), batch.width, tuple(batch.energy))

    def _merge(self) -> None:
        """Merge the last two chunks while the older is at most twice the newer."""
        while len(self._chunks) >= 2 and self._chunks[-2].frames <= 2 * self._chunks[-1].frames:
            a, b = self._chunks[-2], self._chunks[-1]
            parts = []
            for c in (a, b):
                with writing(self.dir / c.name), h5py.File(self.dir / c.name, "r") as f:
                    parts.append(_Batch.read(f))
            self._chunks[-2:] = [self._write_chunk(_Batch.concat(parts), a.start)]

    def _write_header(self, f: h5py.File) -> None:
        for k, v in self._attrs.items():
            f.attrs[k] = v
        f.create_group("energy")
        g = f.create_group("touchdowns")
        g.create_dataset("time", data=self._touchdowns[0])
        g.create_dataset("index", data=self._touchdowns[1])

    def _write_index(self) -> None:
        """Rewrite ``trajectory.h5`` as virtual datasets over the chunks, then delete the
        chunks neither it nor the one before named (a reader that opened the previous
        file a moment ago can still read its chunks)."""
        frames = sum(c.frames for c in self._chunks)
        width = max([self.capacity] + [c.width for c in self._chunks])
        names = list(dict.fromkeys(n for c in self._chunks for n in c.energy))

        def write(tmp: str) -> None:
            with h5py.File(tmp, "w") as f:
                self._write_header(f)
                shapes = {"time": ((frames,), "f8"), "n": ((frames,), "i8"),
                          "positions": ((frames, width, 2), "f8"),
                          "velocities": ((frames, width, 2), "f8")}
                shapes.update({f"energy/{n}": ((frames,), "f8") for n in names})
                for key, (shape, dtype) in shapes.items():
                    layout = h5py.VirtualLayout(shape, dtype)
                    for c in self._chunks:
                        if key.startswith("energy/") and key[7:] not in c.energy:
                            continue
                        src_shape = (c.frames, c.width, 2) if len(shape) == 3 else (c.frames,)
                        src = h5py.VirtualSource(f"{FRAMES}/{c.name}", key, src_shape, dtype)
                        if len(shape) == 3:
                            layout[c.start: c.start + c.frames, : c.width] = src
                        else:
                            layout[c.start: c.start + c.frames] = src
                    f.create_virtual_dataset(key, layout,
                                             fillvalue=0 if dtype == "i8" else np.nan)

        with writing(self.path):
            _replace_atomic(self.path, write)
        named = {c.name for c in self._chunks}
        for p in self.dir.iterdir():
            if p.name not in named | self._kept:
                with contextlib.suppress(OSError):
                    p.unlink()
        self._kept = named


def open_for_reading(path: Path) -> h5py.File:
    """Open a trajectory read-only without HDF5's file lock, so a running simulation's file
    can be looked at (plot, analyse) while it is written (it is replaced, never changed)."""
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
