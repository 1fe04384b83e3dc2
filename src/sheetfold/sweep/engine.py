"""Running a sweep: plan the cases, run them (local process pool or Dask), collect results.

* :class:`LocalExecutor` (:mod:`.local_pool`): one process per case, forked from a server
  that has imported sheetfold and loaded its compiled kernels once; a case killed
  (segfault, out of memory, ``case_timeout``) is recorded as failed and the others go on.
* :class:`DaskExecutor` (:mod:`.dask_cluster`): the same cases as tasks on a
  ``dask.distributed`` cluster, each run by the worker in a child process; a lost worker's
  case is rerun elsewhere by the scheduler, a task that raises is retried ``retries`` times.
  Without a shared filesystem the worker returns the case's small files (and the trajectory
  if asked), which the client writes into ``DIR/cases/<id>/``.
* :class:`GridPlanner` and :class:`BisectPlanner` (:mod:`.planners`) decide which cases to run.
* :class:`SweepReport` (:mod:`.report`) is what :func:`run_sweep` returns.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections import deque
from pathlib import Path
from typing import Any

from .. import io
from . import cases, results, spec as sp
from .cases import STOP_GRACE, Task
from .dask_cluster import (TLS_OPTIONS, DaskExecutor, InsecureSchedulerWarning,
                           insecure_scheduler_message, is_loopback, remote_case,
                           scheduler_security)
from .local_pool import LocalExecutor
from .planners import BisectPlanner, GridPlanner, plan
from .report import SweepReport, SweepProgress

__all__ = [
    "LOCK", "STOP_GRACE", "TABLE_INTERVAL", "TLS_OPTIONS", "BisectPlanner", "DaskExecutor",
    "GridPlanner", "InsecureSchedulerWarning", "LocalExecutor", "SweepReport", "check_out",
    "insecure_scheduler_message", "is_loopback", "make_executor", "plan", "remote_case",
    "run_sweep", "scheduler_security",
]

#: lock file of a sweep's output folder
LOCK = ".sweep.lock"
#: seconds between rewrites of the partial cases.csv during a sweep
TABLE_INTERVAL = 15.0


def _address(spec: sp.SweepSpec, scheduler: str | None) -> str | None:
    address = scheduler if scheduler is not None else spec.scheduler
    return address if address and address != "local" else None


def make_executor(spec: sp.SweepSpec, out: Path, scheduler: str | None, workers: int | None,
                  security=None):
    address = _address(spec, scheduler)
    if address:
        return DaskExecutor(address, out, spec, spec.case_timeout, security=security)
    n = workers or spec.workers or sp.default_workers()
    return LocalExecutor(out, n, spec.case_timeout)


def run_sweep(spec: sp.SweepSpec, out: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, force: bool = False, retry_failed: bool = False,
              progress: bool = True, executor=None,
              tls: dict[str, str | None] | None = None, guard_out: bool = False
              ) -> SweepReport:
    """Run (or resume) a sweep into ``out``; returns the report after writing the tables.

    With ``guard_out`` (``sheetfold sweep``), ``out`` holding a different sweep (see
    :func:`check_out`) is refused unless ``force``, which replaces it.  Without it (the
    studies of ``sheetfold reproduce``, whose sweeps share one case cache) a different sweep
    only rewrites the tables; the finished cases are kept either way.  ``tls``: certificate
    files for a ``tls://`` scheduler (see :func:`scheduler_security`).
    """
    out = Path(out)
    address = _address(spec, scheduler) if executor is None else None
    # TLS settings are checked before anything is written
    security = scheduler_security(address, tls) if address else None
    if tls and any(tls.values()) and not address:
        raise sp.SweepError(TLS_OPTIONS[next(k for k, v in tls.items() if v)][0],
                            next(v for v in tls.values() if v), "given with a tls:// scheduler",
                            "the sweep runs on the local pool")
    if out.exists() and not out.is_dir():
        raise sp.SweepError("--out", str(out), "a folder (this is a file)")
    # checked before anything is written into the folder (a refused one is left as it was)
    replace = guard_out and out.is_dir() and check_out(spec, out, force)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / cases.CASES).mkdir(exist_ok=True)
    except OSError as e:
        raise sp.SweepError("--out", str(out), "a folder that can be created and written",
                            e.strerror or type(e).__name__) from None
    with _lock(out):
        if replace:
            _clear(out)
        return _run(spec, out, scheduler=scheduler, workers=workers, force=force,
                    retry_failed=retry_failed, progress=progress, executor=executor,
                    security=security)


def check_out(spec: sp.SweepSpec, out: Path, force: bool) -> bool:
    """Whether ``out`` holds a different sweep that ``force`` is to replace.

    The same sweep (equal :data:`results.IDENTITY_KEYS`) is resumed; a different one, or a
    single run's folder, is refused (never overwritten) unless ``force``.
    """
    old = results.read_sweep_json(out)
    if old is None:
        # no sweep.json: a new folder, or one with unrelated files (the sweep file itself,
        # say), is fine; a single run's folder is not a sweep's to write into
        run = [n for n in (io.SUMMARY, io.CONFIG, io.TRAJECTORY, io.CHECKPOINT)
               if (out / n).exists()]
        if run and not force:
            raise sp.SweepError("--out", str(out), "a sweep folder (or a new one)",
                                f"it holds a run ({', '.join(run)}): choose another --out, "
                                "or --force to write the sweep into it anyway")
        return False
    if old and results.sweep_identity(old) == results.sweep_data(spec)["identity"]:
        return False
    if force:
        return True
    what = (f"the sweep {old.get('name')!r} (from {old.get('sweep_file')})" if old
            else "an unreadable sweep.json")
    raise sp.SweepError("--out", str(out), "a folder holding this sweep (or none)",
                        f"it holds {what}, which runs other cases: rerun that sweep file to "
                        f"resume it, choose another --out, or add --force to replace it")


def _clear(out: Path) -> None:
    """Remove another sweep's results (``--force`` over a different sweep)."""
    for name in (results.CASES_CSV, results.CASES_PARQUET, results.BISECT_CSV, results.DATASET,
                 results.SWEEP_JSON, "report.txt"):
        (out / name).unlink(missing_ok=True)
    if (out / cases.CASES).is_symlink():
        return  # a case cache shared with other sweeps: not this folder's to empty
    for folder in (out / cases.CASES).iterdir():
        cases.wipe(folder)


@contextlib.contextmanager
def _lock(out: Path):
    """One sweep at a time per output folder (released when the process dies, too)."""
    path = out / LOCK
    f = open(path, "a+")
    try:
        try:
            import fcntl

            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # not POSIX: no lock
            pass
        except OSError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise sp.SweepError("--out", str(out), "a folder no other sweep is writing to",
                                f"{holder} holds {path}") from None
        f.seek(0)
        f.truncate()
        f.write(f"sweep pid {os.getpid()} on {socket.gethostname()}\n")
        f.flush()
        yield
    finally:
        f.close()



def _run(spec: sp.SweepSpec, out: Path, *, scheduler, workers, force, retry_failed, progress,
         executor, security=None) -> SweepReport:
    results.write_sweep_json(out, spec)
    planner = plan(spec)
    ex = executor or make_executor(spec, out, scheduler, workers, security)
    t0 = time.monotonic()
    loop = _SweepLoop(spec, out, planner, ex, force=force, retry_failed=retry_failed,
                      progress=progress)
    interrupted = False
    try:
        loop.run()
    except KeyboardInterrupt:
        interrupted = True
        ex.stop()
    finally:
        loop.bar.close()
        if executor is None:
            ex.close()
    rows = loop.rows()
    table = planner.table()
    written = results.write_tables(out, spec, rows, table, dataset=True)
    where = ex.describe() if hasattr(ex, "describe") else ex.kind
    report = SweepReport(spec.name, out, [r for _, r in rows], table, loop.skipped, loop.ran,
                         interrupted, where, time.monotonic() - t0, written)
    results.write_text_atomic(out / "report.txt", report.text(spec.coord_names) + "\n")
    return report


class _SweepLoop:
    """One invocation's dispatch: planned tasks are started on the executor while it has room
    (or answered from a finished case folder), results are delivered to the planner, which
    may plan more, until nothing is queued or running."""

    def __init__(self, spec: sp.SweepSpec, out: Path, planner, ex, *, force: bool,
                 retry_failed: bool, progress: bool):
        self.spec, self.out, self.planner, self.ex = spec, out, planner, ex
        self.force, self.retry_failed = force, retry_failed
        self.queue: deque[Task] = deque(planner.initial())
        self.delivered: list[tuple[Task, dict[str, Any]]] = []
        self.known: dict[str, dict[str, Any]] = {}  # id -> final record, this invocation
        self.waiting: dict[str, list[Task]] = {}  # id -> tasks waiting on that running case
        self.payloads: dict[str, dict[str, Any]] = {}
        self.forced: set[str] = set()
        self.skipped = self.ran = self.failed = 0
        self.bar = SweepProgress(spec.name, len(self.queue) + planner.remaining(), progress)

    def run(self) -> None:
        last_table = time.monotonic()
        while self.queue or self.waiting:
            while self.queue and self.ex.free():
                self._start(self.queue.popleft())
            self._refresh()
            for cid, rec in self.ex.poll(0.5):
                self._finished(cid, rec)
            if time.monotonic() - last_table > TABLE_INTERVAL:
                results.write_tables(self.out, self.spec, self.rows(), None, dataset=False)
                last_table = time.monotonic()
        self._refresh()

    def rows(self) -> list[tuple[Task, dict[str, Any]]]:
        return _ordered(self.delivered, self.waiting, self.queue)

    def _deliver(self, task: Task, rec: dict[str, Any] | None) -> None:
        row = cases.row(task, rec)
        self.delivered.append((task, row))
        if row["status"] in cases.FAILED:
            self.failed += 1
        self.queue.extend(self.planner.on_result(task, row))

    def _refresh(self) -> None:
        # the bar (and its rate and ETA) counts the cases to run, not those skipped
        done = len(self.delivered)
        total = (done + len(self.queue) + sum(len(v) for v in self.waiting.values())
                 + self.planner.remaining())
        self.bar.update(done - self.skipped, total - self.skipped, done - self.failed,
                        self.ex.active(), self.failed, self.skipped)

    def _start(self, task: Task) -> None:
        """Answer ``task`` from this invocation, the running case or its folder, else run it."""
        if task.id in self.known:
            self._deliver(task, self.known[task.id])
            return
        if task.id in self.waiting:
            self.waiting[task.id].append(task)
            return
        folder = cases.case_dir(self.out, task.id)
        if task.parameters is None:  # invalid configuration: recorded, not run
            rec = cases.base_record(task.payload(), "invalid", final=True,
                                    message=task.error["message"], error=task.error,
                                    finished=cases.now())
            cases.write_record(folder, rec)
            self.known[task.id] = rec
            self._deliver(task, rec)
            return
        rec = cases.read_record(folder)
        redo = (self.force and task.id not in self.forced) or (
            self.retry_failed and cases.is_finished(rec) and rec["status"] != "completed")
        if cases.is_finished(rec) and not redo:
            self.skipped += 1
            self.known[task.id] = rec
            self._deliver(task, rec)
            return
        if redo:
            cases.wipe(folder)
            self.forced.add(task.id)
        self.payloads[task.id] = task.payload(self.spec.analyse)
        self.ex.submit(task, self.payloads[task.id])
        self.waiting[task.id] = [task]
        self.ran += 1

    def _finished(self, cid: str, rec: dict[str, Any] | None) -> None:
        if rec is None or not cases.is_finished(rec):  # defensive: never wait forever
            msg = "the case ended without a final record"
            rec = cases.base_record(self.payloads[cid], "error", final=True, message=msg,
                                    error={"type": "Error", "message": msg},
                                    finished=cases.now())
            cases.write_record(cases.case_dir(self.out, cid), rec)
        self.known[cid] = rec
        for task in self.waiting.pop(cid, []):
            self._deliver(task, rec)


def _ordered(delivered, waiting, queue) -> list[tuple[Task, dict[str, Any]]]:
    """All rows so far in planning order, with not-yet-finished cases as pending rows."""
    rows = list(delivered)
    for tasks in waiting.values():
        rows += [(t, cases.row(t, None)) for t in tasks]
    rows += [(t, cases.row(t, None)) for t in queue]
    return sorted(rows, key=lambda tr: tr[0].index)

