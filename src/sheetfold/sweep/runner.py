"""Running one case in its folder; the code a case process (local or on a Dask worker) runs.

``execute(payload, folder)`` runs the case, resuming from ``checkpoint.npz`` if a previous
attempt left one, and writes ``case.json`` last.  ``python -m sheetfold.sweep.runner FOLDER``
does the same for ``FOLDER/task.json`` (how a Dask worker runs a case in a child process).
"""

from __future__ import annotations

import importlib
import json
import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

from .. import __version__, config, io
from ..params import ParameterError
from ..simulation import UnstableRunError, simulate
from . import cases

#: a run whose resumption fails (a trajectory cut mid-write, say) is restarted this often
FRESH_RESTARTS = 1


def analyser():
    """The fold-analysis hook (``sheetfold.analysis.folds.summarise_run``), made safe.

    Absent module: None (the steady columns stay NaN).  A hook that raises does not fail
    the run: its error goes into ``summary.json`` as ``analysis_error``.
    """
    try:
        mod = importlib.import_module("sheetfold.analysis.folds")
    except ImportError:
        return None
    hook = getattr(mod, "summarise_run", None)
    if hook is None:
        return None

    def safe(out, frames, summary):
        try:
            return hook(out, frames, summary) or {}
        except Exception as e:  # noqa: BLE001 - recorded, the run itself is fine
            return {"analysis_error": f"{type(e).__name__}: {e}"}

    return safe


def _read_summary(folder: Path) -> dict[str, Any] | None:
    try:
        return json.loads((folder / io.SUMMARY).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def execute(payload: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Run the case described by ``payload`` in ``folder``; returns (and writes) its record."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    host = socket.gethostname()
    common = {"host": host, "pid": os.getpid(), "started": cases.now()}

    def finish(status: str, *, final: bool = True, message: str = "", error=None,
               summary=None, **extra) -> dict[str, Any]:
        rec = cases.base_record(payload, status, final=final, message=message, error=error,
                                summary=cases.compact_summary(summary), **common,
                                finished=cases.now(), wall_seconds=time.time() - t0, **extra)
        cases.write_record(folder, rec)
        return rec

    if payload.get("sheetfold_version") != __version__:
        return finish("error", error={
            "type": "VersionMismatch",
            "message": f"this worker has sheetfold {__version__}, the sweep was planned with "
                       f"{payload.get('sheetfold_version')}: install the same version everywhere"})
    try:
        problem = config.from_saved(payload["parameters"])
    except (ParameterError, TypeError, KeyError) as e:
        return finish("invalid", error=cases.error_info(e, False), message=str(e))
    if cases.case_id(problem) != payload["id"]:
        return finish("error", error={"type": "IdMismatch", "message":
                                      "the configuration does not hash to the case id"})

    prev = _read_summary(folder)
    if prev is not None and prev.get("status") == "completed" and (folder / io.CHECKPOINT).exists():
        # finished before its record was written (killed in between): nothing to redo
        return finish("completed", message="completed", summary=prev, resumed=True)

    cases.write_record(folder, cases.base_record(payload, "running", final=False, **common))
    hook = analyser() if payload.get("analyse", True) else None
    resume = (folder / io.CHECKPOINT).exists()
    attempts = 0
    while True:
        attempts += 1
        try:
            result = simulate(problem, folder, progress=False, resume=resume, analyse=hook)
        except UnstableRunError as e:
            return finish("unstable", message=str(e), error={"type": "UnstableRunError",
                                                              "message": str(e)},
                          summary=e.result.summary, resumed=resume)
        except KeyboardInterrupt:
            return finish("interrupted", final=False, message="interrupted; rerun to resume",
                          resumed=resume)
        except Exception as e:  # noqa: BLE001 - recorded as the case's error
            if resume and attempts <= FRESH_RESTARTS:
                # e.g. a trajectory cut mid-write: start the case again from scratch
                for name in (io.CHECKPOINT, io.TRAJECTORY, io.SUMMARY):
                    (folder / name).unlink(missing_ok=True)
                resume = False
                continue
            return finish("error", message=f"{type(e).__name__}: {e}", error=cases.error_info(e),
                          resumed=resume)
        break
    if result.status == "interrupted":
        return finish("interrupted", final=False, message=result.message, resumed=resume,
                      summary=result.summary)
    return finish(result.status, message=result.message, summary=result.summary,
                  resumed=resume)


def warm() -> None:
    """Compile (or load from numba's cache) the kernels once, before cases are forked."""
    try:
        p = config.from_dict({"numerics": {"spacing_lc": 0.13, "contact_stiffness_factor": 10.0},
                              "run": {"fed_length_lc": 0.02, "frames": 1}})
        simulate(p, None)
    except Exception:  # noqa: BLE001 - only an optimisation
        pass


def _stop_like_sigint() -> None:
    """SIGINT, SIGTERM and SIGHUP all interrupt the case (it saves a checkpoint): a signal
    sent to the whole process group (a batch scheduler's SIGTERM, a closed terminal's SIGHUP)
    must leave the running cases resumable, as Ctrl-C does."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.default_int_handler)


def local_child(payload: dict[str, Any], folder: str) -> None:
    """Entry of a local case process (forked from a warm server)."""
    _stop_like_sigint()
    execute(payload, Path(folder))


def _watch_parent(folder: Path, scratch: bool) -> None:
    """Exit when the process that started us dies (a Dask worker lost mid-case)."""
    parent = os.getppid()
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            if scratch:
                cases.wipe(folder)
            os._exit(1)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    folder = Path(argv[0])
    task = json.loads((folder / cases.TASK_JSON).read_text())
    threading.Thread(target=_watch_parent, args=(folder, bool(task.get("scratch"))),
                     daemon=True).start()
    _stop_like_sigint()
    rec = execute(task["payload"], folder)
    return 0 if rec.get("final") else 130


if __name__ == "__main__":
    sys.exit(main())
