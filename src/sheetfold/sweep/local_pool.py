"""The local executor: one process per case, forked from a server that has imported
sheetfold and loaded its compiled kernels once; a case killed (segfault, out of memory,
``case_timeout``) is recorded as failed and the others go on."""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection
import os
import signal
import time
from pathlib import Path
from typing import Any

from . import cases, runner
from .cases import STOP_GRACE, Task, exit_message, killed_record


class LocalExecutor:
    """A pool of case processes on this machine."""

    kind = "local"

    def __init__(self, out: Path, workers: int, timeout: float | None = None):
        self.out, self.workers, self.timeout = Path(out), max(1, workers), timeout
        methods = mp.get_all_start_methods()
        if "forkserver" in methods:
            self.ctx = mp.get_context("forkserver")
            self.ctx.set_forkserver_preload(["sheetfold.sweep._preload"])
        else:
            self.ctx = mp.get_context("spawn")
        self.running: dict[str, dict[str, Any]] = {}
        self.stopping = False

    def describe(self) -> str:
        return f"{self.workers} local process{'es' if self.workers != 1 else ''}"

    def free(self) -> bool:
        return len(self.running) < self.workers

    def active(self) -> int:
        return len(self.running)

    def submit(self, task: Task, payload: dict[str, Any]) -> None:
        folder = cases.case_dir(self.out, task.id)
        folder.mkdir(parents=True, exist_ok=True)
        p = self.ctx.Process(target=runner.local_child, args=(payload, str(folder)),
                             name=f"sheetfold-case-{task.id}", daemon=False)
        p.start()
        self.running[task.id] = {"p": p, "payload": payload, "folder": folder,
                                 "start": time.monotonic(), "timed_out": False}

    def poll(self, timeout: float) -> list[tuple[str, dict[str, Any] | None]]:
        if not self.running:
            time.sleep(min(timeout, 0.05))
            return []
        by_sentinel = {r["p"].sentinel: cid for cid, r in self.running.items()}
        ready = mp.connection.wait(list(by_sentinel), timeout)
        out = []
        for s in ready:
            cid = by_sentinel[s]
            r = self.running.pop(cid)
            r["p"].join()
            out.append((cid, self._record(r)))
        if self.timeout is not None:
            now = time.monotonic()
            for r in self.running.values():
                if not r["timed_out"] and now - r["start"] > self.timeout:
                    r["timed_out"] = True
                    r["p"].kill()
        return out

    def _record(self, r: dict[str, Any]) -> dict[str, Any] | None:
        rec = cases.read_record(r["folder"])
        if cases.is_finished(rec) or (self.stopping and not r["timed_out"]):
            return rec
        wall = time.monotonic() - r["start"]
        if r["timed_out"]:
            rec = killed_record(r["payload"], "timeout",
                                 f"the case ran past sweep.case_timeout = {self.timeout:g} s "
                                 "and was killed", wall_seconds=wall)
        else:
            rec = killed_record(r["payload"], "killed", exit_message(r["p"].exitcode),
                                 wall_seconds=wall)
        cases.write_record(r["folder"], rec)
        return rec

    def stop(self) -> None:
        """Let running cases save their state (SIGINT), then kill what is left."""
        self.stopping = True
        procs = [r["p"] for r in self.running.values()]
        _wait_all(procs, 2.0)
        for p in procs:
            if p.is_alive():
                try:
                    os.kill(p.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        _wait_all(procs, STOP_GRACE)
        for p in procs:
            if p.is_alive():
                p.kill()
        _wait_all(procs, 5.0)
        self.running.clear()

    def close(self) -> None:
        pass


def _wait_all(procs, timeout: float) -> None:
    end = time.monotonic() + timeout
    for p in procs:
        p.join(max(0.0, end - time.monotonic()))
