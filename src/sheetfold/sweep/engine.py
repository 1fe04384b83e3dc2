"""Running a sweep: plan the cases, run them (local process pool or Dask), collect results.

* :class:`LocalExecutor`: one process per case, forked from a server that has imported
  sheetfold and loaded its compiled kernels once; a case killed (segfault, out of memory,
  ``case_timeout``) is recorded as failed and the others go on.
* :class:`DaskExecutor`: the same cases as tasks on a ``dask.distributed`` cluster, each run
  by the worker in a child process; a lost worker's case is rerun elsewhere by the
  scheduler, a task that raises is retried ``retries`` times.  Without a shared filesystem
  the worker returns the case's small files (and the trajectory if asked), which the
  client writes into ``DIR/cases/<id>/``.
* :class:`GridPlanner` and :class:`BisectPlanner` decide which cases to run.
"""

from __future__ import annotations

import contextlib
import ipaddress
import math
import multiprocessing as mp
import multiprocessing.connection
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
import warnings
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import io
from . import cases, results, runner, spec as sp
from .cases import Task

#: lock file of a sweep's output folder
LOCK = ".sweep.lock"
#: seconds between rewrites of the partial cases.csv during a sweep
TABLE_INTERVAL = 15.0
#: seconds a case process gets to save its state after an interrupt before it is killed
STOP_GRACE = 15.0


# -- planners ------------------------------------------------------------------------------

class GridPlanner:
    """Every point of the grid (x zip groups) once."""

    def __init__(self, spec: sp.SweepSpec):
        self.spec = spec
        self.tasks = [Task.make(spec.run_dict(p.assign), p.coords, p.assign, index=i)
                      for i, p in enumerate(spec.points())]

    def initial(self) -> list[Task]:
        return list(self.tasks)

    def on_result(self, task: Task, row: dict[str, Any]) -> list[Task]:
        return []

    def remaining(self) -> int:
        return 0

    def table(self) -> list[dict[str, Any]] | None:
        return None


@dataclass
class _Group:
    coords: dict[str, Any]
    assign: dict[str, Any]
    lo: float
    hi: float
    pending: set = field(default_factory=set)
    values: dict = field(default_factory=dict)  # x -> bool
    round_points: list = field(default_factory=list)
    p_lo: bool | None = None
    rounds: int = 0
    n_cases: int = 0
    status: str = "running"
    message: str = ""


class BisectPlanner:
    """For each grid point, refine [lo, hi] of the bisected key until the predicate flips
    within tolerance.  ``points`` cases per round (1: bisection; more use more workers)."""

    def __init__(self, spec: sp.SweepSpec):
        assert spec.bisect is not None
        self.spec, self.b = spec, spec.bisect
        self.groups = [_Group(p.coords, p.assign, self.b.lo, self.b.hi) for p in spec.points()]
        self.counter = 0

    def _task(self, gi: int, x: float) -> Task:
        g = self.groups[gi]
        g.pending.add(x)
        g.n_cases += 1
        self.counter += 1
        coords = {**g.coords, self.b.dim: x}
        assign = {**g.assign, self.b.key: x}
        return Task.make(self.spec.run_dict(assign), coords, assign, tag=(gi, x),
                         index=self.counter)

    def initial(self) -> list[Task]:
        out = []
        for gi, g in enumerate(self.groups):
            g.round_points = [g.lo, g.hi]
            out += [self._task(gi, g.lo), self._task(gi, g.hi)]
        return out

    def on_result(self, task: Task, row: dict[str, Any]) -> list[Task]:
        gi, x = task.tag
        g = self.groups[gi]
        if x not in g.pending:
            return []
        g.pending.discard(x)
        if g.status != "running":
            return []
        if row.get("status") != "completed":
            g.status = "failed"
            g.message = (f"case {task.id} at {self.b.dim} = {x:g} {row.get('status')}: "
                         f"{row.get('error') or ''}").strip()
            return []
        try:
            g.values[x] = sp.evaluate(self.b.predicate, row)
        except sp.Undefined as e:
            g.status = "failed"
            g.message = (f"the predicate needs {e.args[0]}, which case {task.id} at "
                         f"{self.b.dim} = {x:g} does not have (is sheetfold.analysis.folds "
                         "available?)")
            return []
        if g.pending:
            return []
        return self._advance(gi)

    def _advance(self, gi: int) -> list[Task]:
        g = self.groups[gi]
        if g.p_lo is None:
            g.p_lo = g.values[g.lo]
            if g.values[g.hi] == g.p_lo:
                g.status = "no_transition"
                g.message = (f"the predicate is {g.p_lo} at both ends of "
                             f"[{g.lo:g}, {g.hi:g}]: widen the bracket")
                return []
        else:
            pts = g.round_points
            j = next(i for i in range(1, len(pts)) if g.values[pts[i]] != g.p_lo)
            g.lo, g.hi = pts[j - 1], pts[j]
            g.rounds += 1
        if self.b.converged(g.lo, g.hi):
            g.status = "converged"
            return []
        if g.rounds >= self.b.max_rounds:
            g.status = "max_rounds"
            g.message = f"stopped after {g.rounds} rounds"
            return []
        inner = [x for x in self.b.interior(g.lo, g.hi) if g.lo < x < g.hi]
        if not inner:
            g.status = "converged"
            return []
        g.round_points = [g.lo, *inner, g.hi]
        return [self._task(gi, x) for x in inner]

    def remaining(self) -> int:
        n = 0
        for g in self.groups:
            if g.status == "running":
                lo, hi, r = g.lo, g.hi, 0
                while not self.b.converged(lo, hi) and r < self.b.max_rounds - g.rounds:
                    pts = [lo, *self.b.interior(lo, hi), hi]
                    k = len(pts) // 2
                    lo, hi, r = pts[k - 1], pts[k], r + 1
                n += r * self.b.points
        return n

    def table(self) -> list[dict[str, Any]]:
        d = self.b.dim
        out = []
        for g in self.groups:
            ok = g.status in ("converged", "max_rounds")
            out.append({**g.coords,
                        f"{d}_critical": self.b.midpoint(g.lo, g.hi) if ok else math.nan,
                        f"{d}_lo": g.lo if g.p_lo is not None else math.nan,
                        f"{d}_hi": g.hi if g.p_lo is not None else math.nan,
                        "predicate_at_lo": math.nan if g.p_lo is None else float(g.p_lo),
                        "bisect_status": g.status, "bisect_message": g.message,
                        "rounds": g.rounds, "n_cases": g.n_cases})
        return out


# -- executors -----------------------------------------------------------------------------

def _killed_record(payload: dict, status: str, message: str, **extra) -> dict[str, Any]:
    return cases.base_record(payload, status, final=True, message=message,
                             error={"type": status.capitalize(), "message": message},
                             finished=cases.now(), **extra)


def _exit_message(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        hint = " (out of memory, or killed by hand)" if name == "SIGKILL" else ""
        return f"the case process was killed by {name}{hint}"
    return f"the case process exited with status {code} without a result"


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
            rec = _killed_record(r["payload"], "timeout",
                                 f"the case ran past sweep.case_timeout = {self.timeout:g} s "
                                 "and was killed", wall_seconds=wall)
        else:
            rec = _killed_record(r["payload"], "killed", _exit_message(r["p"].exitcode),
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


def remote_case(payload: dict[str, Any], shared_root: str | None = None,
                keep_trajectory: bool = False, timeout: float | None = None,
                scratch: str | None = None, stop_event: str | None = None) -> dict[str, Any]:
    """A Dask task: run one case in a child process on the worker; return its record and,
    without a shared filesystem, its small files (``summary.json``, ``config.json``, the log,
    and ``trajectory.h5`` with ``keep_trajectory``) as bytes."""
    import shutil

    cid = payload["id"]
    if shared_root is not None:
        root = Path(shared_root)
        if not root.is_dir():
            raise RuntimeError(f"sweep.shared_filesystem is true but {root} does not exist on "
                               f"{socket.gethostname()}: mount it at the same path, or set "
                               "shared_filesystem = false")
        folder = cases.case_dir(root, cid)
        folder.mkdir(parents=True, exist_ok=True)
    else:
        base = Path(scratch or tempfile.gettempdir()) / "sheetfold-sweep"
        base.mkdir(parents=True, exist_ok=True)
        folder = Path(tempfile.mkdtemp(prefix=f"{cid}-", dir=base))
    io.write_json_atomic(folder / cases.TASK_JSON,
                         {"payload": payload, "scratch": shared_root is None})
    try:
        worker = __import__("distributed").get_worker().address
    except Exception:  # noqa: BLE001 - not on a worker (tests call this directly)
        worker = ""
    event = None
    if stop_event:
        try:
            from distributed import Event

            event = Event(stop_event)
        except Exception:  # noqa: BLE001
            event = None
    t0 = time.monotonic()
    status = None
    with open(folder / "runner.log", "ab") as log:
        proc = subprocess.Popen([sys.executable, "-m", "sheetfold.sweep.runner", str(folder)],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            last_check = 0.0
            while True:
                try:
                    proc.wait(timeout=1.0)
                    break
                except subprocess.TimeoutExpired:
                    pass
                now = time.monotonic()
                if timeout is not None and now - t0 > timeout:
                    status = "timeout"
                    proc.kill()
                    proc.wait()
                    break
                if event is not None and now - last_check > 2.0:
                    last_check = now
                    try:
                        stop = event.is_set()
                    except Exception:  # noqa: BLE001
                        stop = False
                    if stop:
                        proc.send_signal(signal.SIGINT)
                        try:
                            proc.wait(timeout=STOP_GRACE)
                        except subprocess.TimeoutExpired:
                            proc.kill()
                            proc.wait()
                        break
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    rec = cases.read_record(folder)
    wall = time.monotonic() - t0
    if not cases.is_finished(rec) and status == "timeout":
        rec = _killed_record(payload, "timeout", f"the case ran past sweep.case_timeout = "
                             f"{timeout:g} s and was killed", wall_seconds=wall)
    elif rec is None or (not cases.is_finished(rec) and rec.get("status") != "interrupted"):
        rec = _killed_record(payload, "killed", _exit_message(proc.returncode),
                             wall_seconds=wall, host=socket.gethostname())
    rec["worker"] = worker
    files: dict[str, bytes] = {}
    if shared_root is None:
        names = [io.SUMMARY, io.CONFIG, "runner.log"] + ([io.TRAJECTORY] if keep_trajectory else [])
        for name in names:
            try:
                files[name] = (folder / name).read_bytes()
            except FileNotFoundError:
                pass
        shutil.rmtree(folder, ignore_errors=True)
    else:
        cases.write_record(folder, rec)
    return {"record": rec, "files": files}


class InsecureSchedulerWarning(UserWarning):
    """A plain-TCP scheduler on another machine: the sweep's traffic is not encrypted."""


#: what --tls-ca-file, --tls-cert and --tls-key name: Security's client-side fields
TLS_OPTIONS = {"ca_file": ("--tls-ca-file", "tls_ca_file"),
               "cert": ("--tls-cert", "tls_client_cert"),
               "key": ("--tls-key", "tls_client_key")}


def _scheme_host(address: str) -> tuple[str, str]:
    """``tcp://[::1]:8786`` -> ("tcp", "::1"); no scheme means tcp, as for Dask."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if rest.startswith("["):
        host = rest[1:].partition("]")[0]
    else:
        host = rest.rpartition(":")[0] if ":" in rest else rest
    return scheme.lower(), host


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or a name) is this machine's loopback interface only."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False  # unresolvable here: assume it is another machine
    return bool(infos) and all(ipaddress.ip_address(i[4][0].split("%")[0]).is_loopback
                               for i in infos)


def insecure_scheduler_message(address: str) -> str | None:
    """The warning for a plain-TCP scheduler on another host, or None."""
    scheme, host = _scheme_host(address)
    if scheme != "tcp" or is_loopback(host):
        return None
    return (f"the scheduler {address} is reached over plain TCP: the sweep's traffic (its "
            "configurations, results and the code Dask runs) is unencrypted and "
            "unauthenticated, so anyone on the network can read or alter it; use "
            "tls://HOST:PORT with certificates (docs/sweeps.md, \"A secure cluster\"), an SSH "
            "tunnel, or a private network")


def scheduler_security(address: str, tls: dict[str, str | None] | None = None):
    """Dask ``Security`` for ``address``: None for a non-TLS scheduler; for ``tls://``, the
    certificate files in ``tls`` (keys of :data:`TLS_OPTIONS`), else Dask's configuration
    ``distributed.comm.tls.ca-file`` / ``.client.cert`` / ``.client.key``."""
    files = {k: v for k, v in (tls or {}).items() if v}
    scheme, _ = _scheme_host(address)
    if scheme != "tls":
        if files:
            opt = TLS_OPTIONS[next(iter(files))][0]
            raise sp.SweepError(opt, files[next(iter(files))], "given with a tls:// scheduler",
                                f"the scheduler is {address}")
        return None
    for k, path in files.items():
        if not Path(path).is_file():
            raise sp.SweepError(TLS_OPTIONS[k][0], path, "an existing certificate file (PEM)")
    try:
        from distributed.security import Security
    except ImportError:
        raise sp.SweepError("--scheduler", address, "usable: install dask[distributed] "
                            "(pip install 'sheetfold[sweep]')") from None
    if files:
        sec = Security(require_encryption=True,
                       **{TLS_OPTIONS[k][1]: v for k, v in files.items()})
    else:
        sec = Security(require_encryption=True)  # fields from Dask's config
    if not (sec.tls_ca_file and sec.tls_client_cert):
        raise sp.SweepError("--scheduler", address, "a TLS scheduler with its certificates given",
                            "pass --tls-ca-file and --tls-cert (and --tls-key unless the key is "
                            "in the certificate file), or set distributed.comm.tls.ca-file and "
                            "distributed.comm.tls.client.cert/.key in Dask's configuration")
    return sec


class DaskExecutor:
    """Cases as tasks on a ``dask.distributed`` scheduler."""

    kind = "dask"

    def __init__(self, address: str, out: Path, spec: sp.SweepSpec, timeout: float | None,
                 connect_timeout: float = 30.0, security=None):
        try:
            from distributed import Client
        except ImportError:
            raise sp.SweepError("--scheduler", address, "usable: install dask[distributed] "
                                "(pip install 'sheetfold[sweep]')") from None
        self.out, self.spec, self.timeout = Path(out), spec, timeout
        msg = insecure_scheduler_message(address)
        if msg:
            warnings.warn(msg, InsecureSchedulerWarning, stacklevel=2)
        try:
            self.client = Client(address, timeout=connect_timeout, set_as_default=False,
                                 security=security)
        except (OSError, TimeoutError) as e:
            raise sp.SweepError("--scheduler", address, "a reachable Dask scheduler",
                                f"{type(e).__name__}: {e}") from None
        self.address = address
        self.token = uuid.uuid4().hex[:8]
        self.stop_name = f"sheetfold-stop-{self.token}"
        self.futures: dict[Any, tuple[str, dict[str, Any]]] = {}
        self.stopping = False
        self._threads = (0.0, 1)

    def describe(self) -> str:
        return f"Dask scheduler {self.address} ({self._nthreads()} worker threads)"

    def _nthreads(self) -> int:
        t, n = self._threads
        if time.monotonic() - t > 2.0:
            try:
                n = sum(self.client.nthreads().values())
            except Exception:  # noqa: BLE001
                pass
            self._threads = (time.monotonic(), n)
        return n

    def free(self) -> bool:
        return True

    def active(self) -> int:
        return min(len(self.futures), self._nthreads())

    def submit(self, task: Task, payload: dict[str, Any]) -> None:
        shared = str(self.out.resolve()) if self.spec.shared_filesystem else None
        fut = self.client.submit(
            remote_case, payload, shared, self.spec.keep_trajectories, self.timeout,
            self.spec.scratch, self.stop_name, key=f"sheetfold-case-{task.id}-{self.token}",
            retries=self.spec.retries, pure=False)
        self.futures[fut] = (task.id, payload)

    def poll(self, timeout: float) -> list[tuple[str, dict[str, Any] | None]]:
        end = time.monotonic() + timeout
        while True:
            done = [f for f in self.futures if f.done()]
            if done or time.monotonic() >= end:
                break
            time.sleep(0.1)
        out = []
        for f in done:
            cid, payload = self.futures.pop(f)
            out.append((cid, self._collect(f, cid, payload)))
        return out

    def _collect(self, f, cid: str, payload: dict[str, Any]) -> dict[str, Any] | None:
        folder = cases.case_dir(self.out, cid)
        if f.status == "finished":
            try:
                res = f.result()
            except Exception as e:  # noqa: BLE001
                return self._failed(folder, payload, e)
            rec = res["record"]
            if not cases.is_finished(rec):
                return rec if self.stopping else self._failed(folder, payload, None,
                                                              "the case returned unfinished")
            if res["files"] or not self.spec.shared_filesystem:
                # no shared filesystem: the worker's files become the case folder
                cases.wipe(folder)
                folder.mkdir(parents=True, exist_ok=True)
                for name, data in res["files"].items():
                    cases.write_bytes_atomic(folder / name, data)
            cases.write_record(folder, rec)  # last: the case is finished once this exists
            return rec
        if f.status == "cancelled" and self.stopping:
            return None
        exc = None
        try:
            exc = f.exception()
        except Exception as e:  # noqa: BLE001 - cancelled
            exc = e
        return self._failed(folder, payload, exc)

    def _failed(self, folder: Path, payload: dict, exc: BaseException | None,
                message: str = "") -> dict[str, Any]:
        name = type(exc).__name__ if exc is not None else ""
        if name == "KilledWorker":
            rec = _killed_record(payload, "killed", "every worker that ran this case died "
                                 f"(dask KilledWorker): {exc}")
        else:
            msg = message or (f"{name}: {exc}" if exc is not None else "unknown failure")
            rec = cases.base_record(payload, "error", final=True, message=msg,
                                    error=cases.error_info(exc) if exc is not None else
                                    {"type": "Error", "message": msg}, finished=cases.now())
        cases.write_record(folder, rec)
        return rec

    def stop(self) -> None:
        self.stopping = True
        try:
            from distributed import Event

            Event(self.stop_name, client=self.client).set()
        except Exception:  # noqa: BLE001
            pass
        try:
            self.client.cancel(list(self.futures))
        except Exception:  # noqa: BLE001
            pass
        self.futures.clear()

    def close(self) -> None:
        try:
            self.client.close(timeout=10)
        except Exception:  # noqa: BLE001
            pass


# -- the sweep -----------------------------------------------------------------------------

@dataclass
class SweepReport:
    """What a sweep did: one row per case, the bisection table, counts and failures."""

    name: str
    out: Path
    rows: list[dict[str, Any]]
    bisect: list[dict[str, Any]] | None
    skipped: int
    ran: int
    interrupted: bool
    where: str
    wall_seconds: float
    written: list[Path] = field(default_factory=list)

    @property
    def counts(self) -> Counter:
        return Counter(r["status"] for r in self.rows)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] in cases.FAILED]

    @property
    def ok(self) -> bool:
        return not self.interrupted and not self.failed and all(
            r["status"] == "completed" for r in self.rows)

    def text(self, coords: list[str] | None = None) -> str:
        c = self.counts
        parts = [f"{c.get('completed', 0)} completed"]
        if self.skipped:
            parts[0] += f" ({self.skipped} already done, skipped)"
        if self.failed:
            parts.append(f"{len(self.failed)} failed")
        pending = len(self.rows) - sum(c.get(s, 0) for s in cases.FINAL)
        if pending:
            parts.append(f"{pending} not finished")
        lines = [f"sweep {self.name}: {len(self.rows)} cases on {self.where} in "
                 f"{self.wall_seconds:.1f} s: " + ", ".join(parts)]
        if self.interrupted:
            lines.append("interrupted: rerun the same command to resume "
                         "(finished cases are kept, running ones continue from their checkpoint)")
        if self.failed:
            by = Counter(r["status"] for r in self.failed)
            lines.append("failed: " + ", ".join(f"{n} {s}" for s, n in sorted(by.items())))
            for r in self.failed:
                where = ", ".join(f"{k}={_fmt(r.get(k))}" for k in (coords or []) if k in r)
                lines.append(f"  {r['id']} [{where}] {r['status']}: {r.get('error') or ''}")
            lines.append(f"  details: {self.out}/cases/<id>/case.json")
        if self.bisect:
            bad = [b for b in self.bisect if b["bisect_status"] not in ("converged", "max_rounds")]
            lines.append(f"bisection: {len(self.bisect) - len(bad)} of {len(self.bisect)} "
                         "brackets found")
            for b in bad:
                lines.append(f"  {b['bisect_status']}: {b['bisect_message']}")
        if self.written:
            lines.append("results: " + ", ".join(str(p) for p in self.written))
        return "\n".join(lines)


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


class _Progress:
    def __init__(self, name: str, total: int, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=name, unit="case", dynamic_ncols=True,
                            mininterval=0.5, file=sys.stderr)

    def update(self, n: int, total: int, done: int, running: int, failed: int,
               skipped: int) -> None:
        if self.bar is None:
            return
        if total != self.bar.total:
            self.bar.total = total
        self.bar.set_postfix_str(f"done={done} running={running} failed={failed} "
                                 f"skipped={skipped}", refresh=False)
        self.bar.update(n - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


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


def plan(spec: sp.SweepSpec):
    return BisectPlanner(spec) if spec.bisect is not None else GridPlanner(spec)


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
    queue: deque[Task] = deque(planner.initial())
    delivered: list[tuple[Task, dict[str, Any]]] = []
    known: dict[str, dict[str, Any]] = {}  # id -> final record, this invocation
    waiting: dict[str, list[Task]] = {}  # id -> tasks waiting on that running case
    payloads: dict[str, dict[str, Any]] = {}
    forced: set[str] = set()
    skipped = ran = failed = 0
    interrupted = False
    bar = _Progress(spec.name, len(queue) + planner.remaining(), progress)
    last_table = time.monotonic()

    def deliver(task: Task, rec: dict[str, Any] | None) -> None:
        nonlocal failed
        row = cases.row(task, rec)
        delivered.append((task, row))
        if row["status"] in cases.FAILED:
            failed += 1
        queue.extend(planner.on_result(task, row))

    def refresh() -> None:
        # the bar (and its rate and ETA) counts the cases to run, not those skipped
        done = len(delivered)
        total = done + len(queue) + sum(len(v) for v in waiting.values()) + planner.remaining()
        bar.update(done - skipped, total - skipped, done - failed, ex.active(), failed, skipped)

    try:
        while queue or waiting:
            while queue and ex.free():
                task = queue.popleft()
                if task.id in known:
                    deliver(task, known[task.id])
                    continue
                if task.id in waiting:
                    waiting[task.id].append(task)
                    continue
                folder = cases.case_dir(out, task.id)
                if task.parameters is None:  # invalid configuration: recorded, not run
                    rec = cases.base_record(task.payload(), "invalid", final=True,
                                            message=task.error["message"], error=task.error,
                                            finished=cases.now())
                    cases.write_record(folder, rec)
                    known[task.id] = rec
                    deliver(task, rec)
                    continue
                rec = cases.read_record(folder)
                redo = (force and task.id not in forced) or (
                    retry_failed and cases.is_finished(rec) and rec["status"] != "completed")
                if cases.is_finished(rec) and not redo:
                    skipped += 1
                    known[task.id] = rec
                    deliver(task, rec)
                    continue
                if redo:
                    cases.wipe(folder)
                    forced.add(task.id)
                payloads[task.id] = task.payload(spec.analyse)
                ex.submit(task, payloads[task.id])
                waiting[task.id] = [task]
                ran += 1
            refresh()
            for cid, rec in ex.poll(0.5):
                if rec is None or not cases.is_finished(rec):  # defensive: never wait forever
                    msg = "the case ended without a final record"
                    rec = cases.base_record(payloads[cid], "error", final=True, message=msg,
                                            error={"type": "Error", "message": msg},
                                            finished=cases.now())
                    cases.write_record(cases.case_dir(out, cid), rec)
                known[cid] = rec
                for task in waiting.pop(cid, []):
                    deliver(task, rec)
            if time.monotonic() - last_table > TABLE_INTERVAL:
                results.write_tables(out, spec, _ordered(delivered, waiting, queue), None,
                                     dataset=False)
                last_table = time.monotonic()
        refresh()
    except KeyboardInterrupt:
        interrupted = True
        ex.stop()
    finally:
        bar.close()
        if executor is None:
            ex.close()
    rows = _ordered(delivered, waiting, queue)
    table = planner.table()
    written = results.write_tables(out, spec, rows, table, dataset=True)
    where = ex.describe() if hasattr(ex, "describe") else ex.kind
    report = SweepReport(spec.name, out, [r for _, r in rows], table, skipped, ran, interrupted,
                         where, time.monotonic() - t0, written)
    results.write_text_atomic(out / "report.txt", report.text(spec.coord_names) + "\n")
    return report


def _ordered(delivered, waiting, queue) -> list[tuple[Task, dict[str, Any]]]:
    """All rows so far in planning order, with not-yet-finished cases as pending rows."""
    rows = list(delivered)
    for tasks in waiting.values():
        rows += [(t, cases.row(t, None)) for t in tasks]
    rows += [(t, cases.row(t, None)) for t in queue]
    return sorted(rows, key=lambda tr: tr[0].index)
