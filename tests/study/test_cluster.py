"""Studies on a running Dask scheduler (``--scheduler``): addresses checked like Zenoh endpoints
(loopback by default; beyond it only tls:// with --allow-remote and certificates), and a loopback
TLS scheduler with one worker, both started here with Dask's own commands, giving the same rows
as the local pool."""
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, STUDY_SCENARIO, study_text
from pki import make_pki

from react_cosim.study import cluster, spec
from react_cosim.study import run as study_run
from react_cosim.study.db import ResultsDB
from react_cosim.wire.endpoints import TlsFiles

SCENARIO = STUDY_SCENARIO
STUDY = study_text("on_a_scheduler")
TLS = TlsFiles(__file__, __file__, __file__)  # files that exist; contents unused by the address check


@pytest.mark.parametrize(("address", "allow", "tls", "words"), [
    ("tcp://10.1.2.3:8786", False, None, "reaches beyond this machine"),
    ("tls://10.1.2.3:8786", False, TLS, "needs --allow-remote"),
    ("tcp://10.1.2.3:8786", True, None, "only tls:// schedulers are allowed"),
    ("tls://10.1.2.3:8786", True, None, "needs --tls-ca, --tls-cert and --tls-key"),
    ("tls://127.0.0.1:8786", False, None, "needs --tls-ca"),
    ("tcp://127.0.0.1:8786", False, TLS, "certificates were given for a plain tcp://"),
    ("127.0.0.1:8786", False, None, "expected tcp://HOST:PORT or tls://HOST:PORT"),
    ("tcp://127.0.0.1:0", False, None, "expected tcp://"),
    ("tcp://scheduler.example.org:8786", True, None, "must be given by IP address"),
    ("udp://127.0.0.1:8786", False, None, "expected tcp://"),
    ("tls://127.0.0.1:8786", False, TlsFiles("/no/ca.pem", __file__, __file__), "--tls-ca /no/ca.pem: file not found"),
])
def test_scheduler_addresses_are_checked(address, allow, tls, words):
    with pytest.raises(cluster.ClusterError, match=None) as exc:
        cluster.check_scheduler(address, allow, tls)
    assert words in str(exc.value)


def test_loopback_and_remote_tls_addresses_are_accepted():
    assert not cluster.check_scheduler("tcp://127.0.0.1:8786").remote
    assert cluster.check_scheduler("tcp://localhost:8786").address == "tcp://127.0.0.1:8786"
    assert cluster.check_scheduler("tls://10.1.2.3:8786", True, TLS).remote


def test_cli_refuses_a_remote_scheduler_in_one_line(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(STUDY)
    for extra, words in ((["--scheduler", "tcp://10.1.2.3:8786"], "needs --allow-remote"),
                         (["--allow-remote"], "apply only with --scheduler"),
                         (["--scheduler", "tls://127.0.0.1:1", "--tls-ca", "x"], "go together")):
        out = subprocess.run([sys.executable, "-m", "react_cosim.cli", "study", str(p), "--out", str(tmp_path / "o"),
                              *extra], capture_output=True, text=True, timeout=120,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert not (tmp_path / "o").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(log: Path, *args) -> subprocess.Popen:
    """``dask ARGS`` in its own process group, its output in ``log``."""
    exe = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if exe is None:
        pytest.skip("the dask command (the 'cluster' extra) is not installed")
    with open(log, "w") as out:
        return subprocess.Popen([exe, *args], stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                                env={**os.environ, "PYTHONPATH": str(ROOT)})


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@pytest.mark.sumo
def test_a_loopback_tls_scheduler_runs_the_study_with_the_same_rows(tmp_path):
    pki = make_pki(tmp_path, "dask")
    port = _free_port()
    tls_args = ["--tls-ca-file", pki.ca, "--tls-cert", pki.cert, "--tls-key", pki.key]
    sched = _dask(tmp_path / "scheduler.log", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                  "--protocol", "tls", "--no-dashboard", *tls_args)
    worker = None
    try:
        address = f"tls://127.0.0.1:{port}"
        worker = _dask(tmp_path / "worker.log", "worker", address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1",
                       "--no-dashboard", "--death-timeout", "60", *tls_args)
        (tmp_path / "s.yaml").write_text(STUDY)
        st = spec.load(tmp_path / "s.yaml")
        scheduler = cluster.check_scheduler(address, False, pki)
        for _ in range(1200):  # the scheduler takes a few seconds to listen (more on a loaded machine)
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                break
            except OSError:
                assert sched.poll() is None, (tmp_path / "scheduler.log").read_text()  # it died: say why
                time.sleep(0.5)
        study_run.run(st, tmp_path / "remote", quiet=True, executor="dask", scheduler=scheduler)
        study_run.run(st, tmp_path / "local", jobs=1, quiet=True)
        a, b = ResultsDB(tmp_path / "local", []), ResultsDB(tmp_path / "remote", [])
        try:
            assert a.rows() == b.rows() and len(a.rows()) == 4
        finally:
            a.close()
            b.close()
        # a client that trusts the scheduler but whose own certificate another CA signed is refused by
        # the scheduler, in one line, and leaves no study folder behind
        other = make_pki(tmp_path, "rogue")
        rogue = TlsFiles(pki.ca, other.cert, other.key)
        with pytest.raises(cluster.ClusterError, match="cannot connect"):
            study_run.run(st, tmp_path / "rogue_out", quiet=True, executor="dask",
                          scheduler=cluster.check_scheduler(address, False, rogue))
        assert not (tmp_path / "rogue_out").exists()
    finally:
        if worker is not None:
            _stop(worker)
        _stop(sched)
