"""The Dask executor: cases as tasks on a ``dask.distributed`` cluster, each run by the
worker in a child process (:func:`remote_case`); a lost worker's case is rerun elsewhere by
the scheduler, a task that raises is retried ``retries`` times.  Without a shared filesystem
the worker returns the case's small files (and the trajectory if asked), which the client
writes into ``DIR/cases/<id>/``.  Also the scheduler's transport security (TLS, the
plain-TCP warning)."""

from __future__ import annotations

import ipaddress
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
import warnings
from pathlib import Path
from typing import Any

from .. import io
from . import cases, spec as sp
from .cases import STOP_GRACE, Task, exit_message, killed_record


def remote_case(payload: dict[str, Any], shared_root: str | None = None,
                keep_trajectory: bool = False, timeout: float | None = None,
                scratch: str | None = None, stop_event: str | None = None) -> dict[str, Any]:
    """A Dask task: run one case in a child process on the worker; return its record and,
    without a shared filesystem, its small files (``summary.json``, ``config.json``, the log,
    and ``trajectory.h5`` with ``keep_trajectory``) as bytes."""
    import shutil

    folder = _remote_folder(payload["id"], shared_root, scratch)
    io.write_json_atomic(folder / cases.TASK_JSON,
                         {"payload": payload, "scratch": shared_root is None})
    try:
        worker = __import__("distributed").get_worker().address
    except Exception:  # noqa: BLE001 - not on a worker (tests call this directly)
        worker = ""
    event = _stop_event(stop_event)
    t0 = time.monotonic()
    with open(folder / "runner.log", "ab") as log:
        proc = subprocess.Popen([sys.executable, "-m", "sheetfold.sweep.runner", str(folder)],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            status = _supervise(proc, t0, timeout, event)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    rec = cases.read_record(folder)
    wall = time.monotonic() - t0
    if not cases.is_finished(rec) and status == "timeout":
        rec = killed_record(payload, "timeout", f"the case ran past sweep.case_timeout = "
                            f"{timeout:g} s and was killed", wall_seconds=wall)
    elif rec is None or (not cases.is_finished(rec) and rec.get("status") != "interrupted"):
        rec = killed_record(payload, "killed", exit_message(proc.returncode),
                            wall_seconds=wall, host=socket.gethostname())
    rec["worker"] = worker
    files: dict[str, bytes] = {}
    if shared_root is None:
        files = _small_files(folder, keep_trajectory)
        shutil.rmtree(folder, ignore_errors=True)
    else:
        cases.write_record(folder, rec)
    return {"record": rec, "files": files}


def _remote_folder(cid: str, shared_root: str | None, scratch: str | None) -> Path:
    """The case's folder on the worker: in the shared output folder, else a fresh scratch one."""
    if shared_root is not None:
        root = Path(shared_root)
        if not root.is_dir():
            raise RuntimeError(f"sweep.shared_filesystem is true but {root} does not exist on "
                               f"{socket.gethostname()}: mount it at the same path, or set "
                               "shared_filesystem = false")
        folder = cases.case_dir(root, cid)
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    base = Path(scratch or tempfile.gettempdir()) / "sheetfold-sweep"
    base.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f"{cid}-", dir=base))


def _stop_event(name: str | None):
    """The client's stop signal (a Dask ``Event``), or None without one."""
    if not name:
        return None
    try:
        from distributed import Event

        return Event(name)
    except Exception:  # noqa: BLE001
        return None


def _supervise(proc: subprocess.Popen, t0: float, timeout: float | None, event) -> str | None:
    """Wait for the case process; "timeout" if it ran past ``timeout`` s and was killed.

    When ``event`` is set (the client stops the sweep) the process gets SIGINT and
    ``STOP_GRACE`` s to save its state, as a local case does."""
    last_check = 0.0
    while True:
        try:
            proc.wait(timeout=1.0)
            return None
        except subprocess.TimeoutExpired:
            pass
        now = time.monotonic()
        if timeout is not None and now - t0 > timeout:
            proc.kill()
            proc.wait()
            return "timeout"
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
                return None


def _small_files(folder: Path, keep_trajectory: bool) -> dict[str, bytes]:
    """The case's files the worker returns when the client cannot read its folder."""
    files: dict[str, bytes] = {}
    names = [io.SUMMARY, io.CONFIG, "runner.log"] + ([io.TRAJECTORY] if keep_trajectory else [])
    for name in names:
        try:
            files[name] = (folder / name).read_bytes()
        except FileNotFoundError:
            pass
    return files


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
            rec = killed_record(payload, "killed", "every worker that ran this case died "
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
