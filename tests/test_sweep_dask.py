"""Sweeps on a real Dask cluster on loopback: a `dask scheduler` and two `dask worker`
processes.  One test runs a small sweep through them; another kills a worker while it runs
a case and checks that the sweep still completes with every result."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from sheetfold import cli, io  # noqa: E402
from sheetfold.sweep import cases, engine, spec as sp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "examples" / "dynamic.toml"
HOST = "127.0.0.1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def wait_for(cond, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Cluster:
    """A scheduler and ``n`` single-threaded workers (no nanny: killing one kills it);
    with ``certs`` (:func:`temporary_certificates`) every connection is TLS."""

    def __init__(self, tmp: Path, n: int = 2, certs: dict[str, Path] | None = None):
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.workers: dict[str, subprocess.Popen] = {}
        port = free_port()
        scheme = "tls" if certs else "tcp"
        self.address = f"{scheme}://{HOST}:{port}"
        tls = [] if not certs else ["--tls-ca-file", str(certs["ca_file"]),
                                    "--tls-cert", str(certs["cert"]),
                                    "--tls-key", str(certs["key"])]
        security = None if not certs else distributed.security.Security(
            require_encryption=True, tls_ca_file=str(certs["ca_file"]),
            tls_client_cert=str(certs["cert"]), tls_client_key=str(certs["key"]))
        try:
            self._start(["scheduler", "--host", HOST, "--port", str(port), "--no-dashboard",
                         "--protocol", scheme, *tls], "scheduler")
            wait_for(lambda: self._listening(port), 60, "the scheduler to listen")
            for i in range(n):
                wport = free_port()
                p = self._start(["worker", self.address, "--nworkers", "1", "--nthreads", "1",
                                 "--no-dashboard", "--no-nanny", "--host", HOST,
                                 "--worker-port", str(wport), "--name", f"w{i}",
                                 "--local-directory", str(tmp / f"w{i}"), *tls], f"w{i}")
                self.workers[f"{scheme}://{HOST}:{wport}"] = p
            with distributed.Client(self.address, timeout=30, set_as_default=False,
                                    security=security) as c:
                c.wait_for_workers(n, timeout=60)
        except BaseException:
            self.close()
            raise

    def _start(self, args: list[str], name: str) -> subprocess.Popen:
        log = open(self.tmp / f"{name}.log", "wb")
        p = subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=log,
                             stderr=subprocess.STDOUT, cwd=self.tmp)
        log.close()
        self.procs.append(p)
        return p

    @staticmethod
    def _listening(port: int) -> bool:
        try:
            with socket.create_connection((HOST, port), timeout=1):
                return True
        except OSError:
            return False

    def close(self) -> None:
        for p in reversed(self.procs):  # workers, then the scheduler
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)


@pytest.fixture
def cluster(tmp_path):
    folder = tmp_path / "cluster"
    folder.mkdir()
    c = Cluster(folder)
    try:
        yield c
    finally:
        c.close()


def sweep_file(tmp_path: Path, body: str, fed_length_lc: float = 0.3) -> Path:
    f = tmp_path / "sweep.toml"
    f.write_text(f"""
base = "{BASE}"
[base_overrides]
"numerics.spacing_lc" = 0.13
"numerics.contact_stiffness_factor" = 10.0
"run.fed_length_lc" = {fed_length_lc}
"run.frames" = 5
{body}
""")
    return f


def test_sweep_on_a_dask_cluster(tmp_path, cluster):
    f = sweep_file(tmp_path, f"""
[sweep]
keep_trajectories = true
scratch = "{tmp_path / 'scratch'}"
[grid]
"feed.froude" = [0.5, 1.0]
"sheet.viscosity_ratio" = [0, 2]
""")
    out = tmp_path / "out"
    assert cli.main(["sweep", str(f), "--out", str(out), "--scheduler", cluster.address,
                     "--quiet"]) == 0
    s = sp.load(f)
    planned = {t.id for t in engine.plan(s).initial()}  # the same ids as a local sweep
    seen_workers = set()
    for cid in planned:
        folder = out / "cases" / cid
        rec = json.loads((folder / "case.json").read_text())
        assert rec["status"] == "completed" and rec["final"]
        seen_workers.add(rec["worker"])
        # no shared filesystem assumed: the worker's files were shipped back
        summary = json.loads((folder / io.SUMMARY).read_text())
        assert summary["status"] == "completed" and summary["stats"]["steps"] > 0
        assert (folder / io.CONFIG).exists()
        assert len(io.Trajectory(folder)) > 1  # keep_trajectories = true
    assert seen_workers <= set(cluster.workers)
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(out / "dataset.nc") as ds:
        assert dict(ds.sizes) == {"froude": 2, "viscosity_ratio": 2}
        assert (ds.status == "completed").all()
    # the worker scratch folders are cleaned up
    assert not any((tmp_path / "scratch" / "sheetfold-sweep").iterdir())

    # with a shared filesystem the workers write into DIR directly; a rerun skips all
    f2 = sweep_file(tmp_path, """
[sweep]
shared_filesystem = true
[grid]
"feed.froude" = [0.5, 2.0]
""")
    out2 = tmp_path / "out2"
    rep = engine.run_sweep(sp.load(f2), out2, scheduler=cluster.address, progress=False)
    assert rep.ok and rep.ran == 2
    for r in rep.rows:
        assert (out2 / "cases" / r["id"] / io.TRAJECTORY).exists()
    rep = engine.run_sweep(sp.load(f2), out2, scheduler=cluster.address, progress=False)
    assert rep.ok and rep.skipped == 2 and rep.ran == 0


def test_a_lost_worker_does_not_lose_cases(tmp_path, cluster):
    """Kill (SIGKILL) the worker running a case mid-way: the scheduler reruns it on the
    other worker and the sweep completes with every result."""
    f = sweep_file(tmp_path, f"""
[sweep]
scratch = "{tmp_path / 'scratch'}"
[grid]
"feed.froude" = [0.5, 0.55, 0.6, 0.65]
""", fed_length_lc=12.0)
    s = sp.load(f)
    out = tmp_path / "out"
    box: dict = {}

    def run():
        try:
            box["report"] = engine.run_sweep(s, out, scheduler=cluster.address, progress=False)
        except BaseException as e:  # noqa: BLE001 - reported by the test
            box["error"] = e

    th = threading.Thread(target=run, daemon=True)
    th.start()
    killed = None
    scratch = tmp_path / "scratch" / "sheetfold-sweep"

    def running_case():
        for f in scratch.glob("*/case.json"):
            rec = cases.read_record(f.parent)
            if rec and rec.get("status") == "running":
                return rec["id"]
        return None

    try:
        with distributed.Client(cluster.address, timeout=30, set_as_default=False) as mon:
            victim = wait_for(running_case, 60, "a case to be running on a worker")
            killed = next(w for w, keys in mon.processing().items()
                          if any(victim in str(k) for k in keys))
            proc = cluster.workers[killed]
            proc.send_signal(signal.SIGKILL)
            proc.wait(10)
    finally:
        th.join(180)
    assert not th.is_alive(), "the sweep did not finish"
    assert "error" not in box, box.get("error")
    rep = box["report"]
    assert rep.ok, rep.text(s.coord_names)
    assert len(rep.rows) == 4 and all(r["status"] == "completed" for r in rep.rows)
    for r in rep.rows:
        rec = cases.read_record(out / "cases" / r["id"])
        assert rec["final"] and (out / "cases" / r["id"] / io.SUMMARY).exists()
    # the case that was running on the killed worker was rerun on the other one
    assert cases.read_record(out / "cases" / victim)["worker"] != killed
    # the orphaned case process of the killed worker noticed and cleaned its scratch folder
    wait_for(lambda: not any(scratch.iterdir()), 20,
             "the orphaned case to clean up")


# -- a secure cluster ----------------------------------------------------------------------

def temporary_certificates(folder: Path) -> dict[str, Path]:
    """A self-signed certificate and its key (Dask's ``Security.temporary``, which needs the
    ``cryptography`` package), written to PEM files: the certificate is its own authority, and
    the one pair serves the scheduler, the workers and the client."""
    sec = distributed.security.Security.temporary()
    paths = {"ca_file": folder / "ca.pem", "cert": folder / "cert.pem", "key": folder / "key.pem"}
    paths["ca_file"].write_text(sec.tls_ca_file)
    paths["cert"].write_text(sec.tls_client_cert)
    paths["key"].write_text(sec.tls_client_key)
    for p in paths.values():
        p.chmod(0o600)
    return paths


@pytest.fixture
def tls_cluster(tmp_path):
    folder = tmp_path / "tls-cluster"
    folder.mkdir()
    certs = temporary_certificates(folder)
    c = Cluster(folder, n=1, certs=certs)
    c.certs = certs
    try:
        yield c
    finally:
        c.close()


def test_sweep_on_a_tls_cluster(tmp_path, tls_cluster, capsys):
    f = sweep_file(tmp_path, '[grid]\n"feed.froude" = [1.0, 2.0]')
    certs = tls_cluster.certs
    assert tls_cluster.address.startswith("tls://127.0.0.1:")

    # without certificates a tls:// scheduler is refused before anything is written
    out = tmp_path / "out"
    assert cli.main(["sweep", str(f), "--out", str(out), "--scheduler", tls_cluster.address,
                     "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "--tls-ca-file" in err and "distributed.comm.tls" in err
    assert not out.exists()

    # certificates from the options
    assert cli.main(["sweep", str(f), "--out", str(out), "--scheduler", tls_cluster.address,
                     "--tls-ca-file", str(certs["ca_file"]), "--tls-cert", str(certs["cert"]),
                     "--tls-key", str(certs["key"]), "--quiet"]) == 0
    for cid in (t.id for t in engine.plan(sp.load(f)).initial()):
        rec = cases.read_record(out / "cases" / cid)
        assert rec["status"] == "completed" and rec["worker"].startswith("tls://127.0.0.1:")
    assert "warning" not in capsys.readouterr().err  # TLS: nothing to warn about

    # certificates from Dask's configuration (distributed.comm.tls.*), no options
    dask = pytest.importorskip("dask")
    out2 = tmp_path / "out2"
    with dask.config.set({"distributed.comm.tls.ca-file": str(certs["ca_file"]),
                          "distributed.comm.tls.client.cert": str(certs["cert"]),
                          "distributed.comm.tls.client.key": str(certs["key"])}):
        rep = engine.run_sweep(sp.load(f), out2, scheduler=tls_cluster.address, progress=False)
    assert rep.ok and rep.ran == 2


def test_tls_options_are_checked(tmp_path, capsys):
    f = sweep_file(tmp_path, '[grid]\n"feed.froude" = [1.0]')
    out = tmp_path / "out"
    missing = tmp_path / "nope.pem"
    assert cli.main(["sweep", str(f), "--out", str(out), "--scheduler", f"tls://{HOST}:1",
                     "--tls-ca-file", str(missing), "--tls-cert", str(missing), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--tls-ca-file" in err and str(missing) in err
    # certificates are for a tls:// scheduler only
    (tmp_path / "ca.pem").write_text("x")
    assert cli.main(["sweep", str(f), "--out", str(out), "--tls-ca-file",
                     str(tmp_path / "ca.pem"), "--quiet"]) == 2
    assert "tls://" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("address, warned", [
    ("tcp://192.0.2.7:8786", True),      # another machine (TEST-NET-1, never contacted)
    ("192.0.2.7:8786", True),            # no scheme is tcp for Dask
    ("tcp://[2001:db8::1]:8786", True),
    ("tcp://127.0.0.1:8786", False),
    ("tcp://localhost:8786", False),
    ("tcp://[::1]:8786", False),
    ("tls://192.0.2.7:8786", False),     # encrypted
])
def test_plain_tcp_to_another_host_is_warned(address, warned):
    msg = engine.insecure_scheduler_message(address)
    assert (msg is not None) == warned
    if warned:
        assert address in msg and "unencrypted" in msg


def test_the_warning_reaches_the_user(tmp_path, capsys, monkeypatch):
    # the executor warns before it connects; the connection is made to fail at once, so no
    # packet leaves this machine
    def refuse(*a, **k):
        raise OSError("connection refused (test)")

    monkeypatch.setattr(distributed, "Client", refuse)
    f = sweep_file(tmp_path, '[grid]\n"feed.froude" = [1.0]')
    assert cli.main(["sweep", str(f), "--out", str(tmp_path / "out"), "--scheduler",
                     "tcp://192.0.2.7:8786", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "sheetfold: warning: the scheduler tcp://192.0.2.7:8786" in err
    assert "unencrypted" in err and "tls://" in err
