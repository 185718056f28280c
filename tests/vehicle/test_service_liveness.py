"""Planner-service liveness in runs with the vlm planner: a paused service is waited for (rows as
unpaused), a started one that dies is started again, an external one that dies fails the running
episode and the remaining seeds in one line each (summary.json written, no traceback), a killed
run leaves no process behind, and a flood of rogue queries on the service's key cannot stop a run.
The client's liveness rule (gone only when nothing listens on the endpoint) is tested on its own."""
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import psutil
import pytest
from conftest import ROOT

from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.vlm import client
from react_cosim.vehicle.vlm.paths import shipped_model_dir, weights_sha256
from react_cosim.wire import keys, planner_wire, zsession

pytestmark = [pytest.mark.zenoh, pytest.mark.sumo]
HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"  # vlm queries from about 86 s on
PAUSE_S = 20.0  # past Zenoh's lease (10 s) and the old client's three 5-second looks for the token
ENV = {**os.environ, "HF_HUB_OFFLINE": "1"}


def _want() -> dict:
    return client.want_of(VlmSettings(), 6, weights_sha256(shipped_model_dir()))


def _serve_in_thread(info):
    """A planner service in this process on ``info``'s endpoint: (stop event, thread, session)."""
    from react_cosim.vehicle.vlm.service import PlannerService

    svc = PlannerService(VlmSettings(), max_batch=2, max_wait_ms=1.0)
    session = zsession.open_session(listen=[info.endpoint])
    stop, ready = threading.Event(), threading.Event()
    t = threading.Thread(target=svc.serve, args=(session, info, stop, ready.set), daemon=True)
    t.start()
    assert ready.wait(60)
    return stop, t, session


def test_the_client_waits_while_the_endpoint_listens_and_fails_once_it_refuses(monkeypatch):
    """No token but a listening endpoint (what a stopped service looks like once its link is gone):
    the client waits and asks again when the service is back; a refused endpoint: gone, at once."""
    monkeypatch.setattr(client, "BACK_POLL_S", 0.2)
    info = client.new_service(f"tcp/127.0.0.1:{zsession.free_port()}")
    host, port = info.endpoint.split("/")[1].split(":")
    assert client.endpoint_refuses(info.endpoint)
    stop, t, session = _serve_in_thread(info)
    c = client.ServiceClient(info, _want(), ready_wait_s=30)
    prompt, bev = "ego speed 10.0 m/s; alert: crash ahead 30 m", np.zeros((2, 64, 64, 3), np.uint8)
    try:
        expected = c.generate(prompt, bev)[:2]
        stop.set()
        t.join(30)
        zsession.close_all(session, [])  # the service's link and token are gone ...
        paused = socket.create_server((host, int(port)))  # ... but its endpoint still accepts (a stopped process)
        assert not client.endpoint_refuses(info.endpoint)
        got = []
        asker = threading.Thread(target=lambda: got.append(c.generate(prompt, bev)[:2]), daemon=True)
        asker.start()
        asker.join(8.0)
        assert asker.is_alive() and not got  # waited for, not declared gone (the old client gave up here)
        paused.close()
        stop, t, session = _serve_in_thread(info)  # resumed
        asker.join(120)
        assert got == [expected]
        stop.set()
        t.join(30)
        zsession.close_all(session, [])
        with pytest.raises(client.PlannerServiceError, match="is gone"):
            c.generate(prompt, bev)
    finally:
        stop.set()
        c.close()


def _run(args: list, out, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "run", str(HIGHWAY), *map(str, args), "--out",
                             str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True, env=ENV, **kw)


def _read(proc, ready: threading.Event | None = None) -> list:
    lines = []

    def read() -> None:
        for line in proc.stderr:
            lines.append(line)
            if ready is not None and "planner service: ready" in line:
                ready.set()
        if ready is not None:
            ready.set()

    threading.Thread(target=read, daemon=True).start()
    return lines


def _when_querying(service: psutil.Process, timeout_s: float = 240.0) -> None:
    """Until the service spends CPU after its warm-up: the egos' queries have started."""
    base, deadline = sum(service.cpu_times()[:2]), time.monotonic() + timeout_s
    while sum(service.cpu_times()[:2]) - base < 0.3 and time.monotonic() < deadline:
        time.sleep(0.05)


def _left_of(run_pid: int) -> list:
    """Processes still running that the run started (they carry its --parent-pid)."""
    left = []
    for p in psutil.process_iter():
        try:
            if f"--parent-pid {run_pid}" in " ".join(p.cmdline()) and p.status() != psutil.STATUS_ZOMBIE:
                left.append(p)
        except psutil.Error:
            pass
    return left


def _finish(proc, timeout_s: float = 400.0) -> list:
    """Wait for the run (bounding the test only), then kill anything it left; return what was left."""
    try:
        proc.wait(timeout_s)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    deadline = time.monotonic() + 15
    while _left_of(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = _left_of(proc.pid)
    for p in left:
        p.kill()
    return left


def _running(p: psutil.Process) -> bool:
    """Whether ``p`` still runs (an exited child that nobody reaped yet does not)."""
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def _rows(out) -> list[dict]:
    return list(csv.DictReader(open(out / "episodes.csv")))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Seeds 0:2 with the vlm planner, in-process and each ego with its own model."""
    out = tmp_path_factory.mktemp("ref") / "ref"
    r = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", str(HIGHWAY), "--seeds", "0:2", "--planner", "vlm",
                        "--in-process", "--no-planner-server", "--quiet", "--out", str(out)], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return _rows(out)


def _started_service(proc) -> psutil.Process:
    return next(c for c in psutil.Process(proc.pid).children() if "planner-server" in " ".join(c.cmdline()))


@pytest.mark.slow
def test_a_paused_planner_service_is_waited_for(tmp_path, reference):
    out = tmp_path / "paused"
    ready = threading.Event()
    proc = _run(["--seeds", "0:1", "--planner", "vlm"], out)
    lines = _read(proc, ready)
    try:
        assert ready.wait(240) and proc.poll() is None, "".join(lines)[-2000:]
        service = _started_service(proc)
        _when_querying(service)
        service.send_signal(signal.SIGSTOP)
        time.sleep(PAUSE_S)
        service.send_signal(signal.SIGCONT)
    finally:
        left = _finish(proc)
    err = "".join(lines)
    assert proc.returncode == 0 and "Traceback" not in err, err[-3000:]
    assert _rows(out) == reference[:1] and not left


@pytest.mark.slow
def test_a_started_planner_service_that_dies_is_started_again(tmp_path, reference):
    out = tmp_path / "killed"
    ready = threading.Event()
    proc = _run(["--seeds", "0:2", "--planner", "vlm"], out)
    lines = _read(proc, ready)
    try:
        assert ready.wait(240) and proc.poll() is None, "".join(lines)[-2000:]
        service = _started_service(proc)
        _when_querying(service)
        service.kill()
    finally:
        left = _finish(proc)  # the old run waited for its respawned ego without end
    err = "".join(lines)
    rows = _rows(out)
    assert proc.returncode == 1 and "Traceback" not in err, err[-3000:]
    assert rows[0]["status"] == "failed" and "planner service" in rows[0]["message"] and "gone" in rows[0]["message"]
    assert "starting it again" in err and rows[1] == reference[1]
    assert (out / "summary.json").exists() and not left


def _external_service(tmp_path, *extra):
    """A planner-server started on its own: (process, its endpoint, its service file)."""
    endpoint = f"tcp/127.0.0.1:{zsession.free_port()}"
    service_file = tmp_path / "planner.service"
    srv = subprocess.Popen([sys.executable, "-m", "react_cosim.cli", "planner-server", "--service-file", str(service_file),
                            "--listen", endpoint, "--workers", "1", *map(str, extra)], cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    line = srv.stdout.readline()
    assert line.startswith("ready "), line
    return srv, endpoint, service_file


@pytest.mark.slow
@pytest.mark.parametrize("topology", ["zenoh", "in-process"])
def test_an_external_planner_service_killed_mid_run_fails_in_one_line(tmp_path, topology):
    srv, endpoint, service_file = _external_service(tmp_path)
    out = tmp_path / "run"
    extra = ["--in-process"] if topology == "in-process" else []
    proc = _run(["--seeds", "0:2", "--planner", "vlm", "--planner-server", endpoint, "--planner-service-file",
                 service_file, *extra], out)
    lines = _read(proc)
    try:
        _when_querying(psutil.Process(srv.pid))
        srv.kill()
        srv.wait(30)
    finally:
        left = _finish(proc)  # the old run ended in a PlannerServiceError traceback (in-process) or waited
    err = "".join(lines)
    rows = _rows(out)
    assert proc.returncode == 1 and "Traceback" not in err, err[-3000:]
    assert [r["status"] for r in rows] == ["failed", "failed"]
    assert "planner service" in rows[0]["message"] and "gone" in rows[0]["message"]
    assert rows[1]["message"].startswith("not run: the planner service") and "--resume" in err
    assert (out / "summary.json").exists() and not left


@pytest.mark.slow
def test_a_killed_run_leaves_no_process_behind_while_its_ego_waits_for_the_service(tmp_path):
    """SIGKILL of the run while its ego waits for a service that does not answer (its endpoint
    listens, as a paused one's does): the ego and the RSU end by themselves (the old ego, busy
    waiting up to 600 s for the service, never looked at its parent)."""
    info = client.new_service(f"tcp/127.0.0.1:{zsession.free_port()}")
    service_file = tmp_path / "planner.service"
    client.write_service_file(service_file, info)
    host, port = info.endpoint.split("/")[1].split(":")
    listening = socket.create_server((host, int(port)))
    waiting = threading.Event()
    proc = _run(["--seeds", "0:1", "--planner", "vlm", "--planner-server", info.endpoint, "--planner-service-file",
                 service_file], tmp_path / "run")
    lines = []

    def read() -> None:
        for line in proc.stderr:
            lines.append(line)
            if "still waiting for ego ego0 (getting ready" in line:
                waiting.set()
        waiting.set()

    threading.Thread(target=read, daemon=True).start()
    alive = []
    try:
        assert waiting.wait(300) and proc.poll() is None, "".join(lines)[-2000:]
        children = psutil.Process(proc.pid).children()
        proc.kill()
        proc.wait(30)
        deadline = time.monotonic() + 60  # bounds the test only
        while (alive := [c for c in children if _running(c)]) and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        for p in alive:
            p.kill()
        listening.close()
    assert len(children) == 2 and not alive, alive


def _flood(endpoint: str, service_id: str, stop: threading.Event, sent: list) -> None:
    """A rogue querier on the service's key: junk and unsigned queries, bounded in count and time."""
    session = zsession.open_session(connect=[endpoint])
    key = keys.planner_query(service_id)
    bev = np.zeros((2, 64, 64, 3), np.uint8)
    forged = planner_wire.encode_query(bytes(32), service_id, "mallory", 1, 1, "p" * 2000, bev, _want())
    big = planner_wire.encode_query(bytes(32), service_id, "mallory", 1, 1, "p" * 60000, bev, _want())  # 64 KB header
    junk = [b"x" * 64, b"\x00\x00\x00\x05{}", b"\x00\x00\x10\x00" + b"{" * 4096, forged, big]
    n, deadline = 0, time.monotonic() + 600
    try:
        while not stop.is_set() and time.monotonic() < deadline and n < 2_000_000:
            for payload in junk:
                session.get(key, lambda reply: None, payload=payload, timeout=1.0)
                n += 1
    finally:
        sent.append(n)
        zsession.close_all(session, [])


def _run_flooded(tmp_path, flooders: list, *service_args) -> tuple:
    """One seed of the highway run against an external service while ``flooders`` (functions of
    (service info, stop event, list of counts sent)) flood its key, each in a thread: (process,
    its stderr, processes left behind, run folder, counts sent)."""
    srv, endpoint, service_file = _external_service(tmp_path, *service_args)
    info = client.read_service_file(service_file)
    stop, sent = threading.Event(), []
    threads = [threading.Thread(target=f, args=(info, stop, sent), daemon=True) for f in flooders]
    for t in threads:
        t.start()
    out = tmp_path / "flooded"
    try:
        time.sleep(2.0)  # the flood is under way before the run asks anything
        proc = _run(["--seeds", "0:1", "--planner", "vlm", "--planner-server", endpoint, "--planner-service-file",
                     service_file], out)
        lines = _read(proc)
        left = _finish(proc, 500)  # bounds the test only (the old run had not finished after 417 s)
    finally:
        stop.set()
        for t in threads:
            t.join(30)
        srv.terminate()
        srv.wait(60)
    assert len(sent) == len(flooders), sent
    return proc, "".join(lines), left, out, sent


@pytest.mark.slow
def test_a_flood_of_rogue_queries_on_the_service_key_does_not_stop_the_run(tmp_path, reference):
    def rogue(info, stop, sent):
        _flood(info.endpoint, info.service_id, stop, sent)

    proc, err, left, out, sent = _run_flooded(tmp_path, [rogue, rogue])
    assert proc.returncode == 0 and "Traceback" not in err, err[-3000:]
    assert _rows(out) == reference[:1] and not left
    assert min(sent) > 1000, sent


def _authentic_flood(info, stop: threading.Event, sent: list) -> None:
    """A client holding the service secret (a stolen service file, or a runaway ego) that sends
    signed, fresh queries as fast as Zenoh takes them, never waiting for an answer; bounded in
    count and time."""
    session = zsession.open_session(connect=[info.endpoint])
    key = keys.planner_query(info.service_id)
    bev = np.zeros((2, 64, 64, 3), np.uint8)
    want = _want()
    n, deadline = 0, time.monotonic() + 600
    try:
        while not stop.is_set() and time.monotonic() < deadline and n < 500_000:
            n += 1
            payload = planner_wire.encode_query(info.secret, info.service_id, "mallory", 1, n,
                                                "ego speed 30.0 m/s; alert: crash ahead 40 m", bev, want)
            session.get(key, lambda reply: None, payload=payload, timeout=600.0)
            if n % 64 == 0:
                time.sleep(0.01)  # leaves the GIL to this process's Zenoh threads now and then
    finally:
        sent.append(n)
        zsession.close_all(session, [])


@pytest.mark.slow
def test_a_flood_of_authentic_queries_from_one_client_does_not_starve_the_run(tmp_path, reference):
    """Issue 26's flood: the service took queries first come, first served from one queue of 1024,
    so a client that keeps it full made every genuine query wait behind about 1,000 others or be
    dropped at overflow, and the run did not finish. Now queries are taken round robin over
    clients, at most 32 waiting per client: the run gives the unflooded rows."""
    stats = tmp_path / "service-stats.json"
    proc, err, left, out, _ = _run_flooded(tmp_path, [_authentic_flood], "--stats-file", stats)
    assert proc.returncode == 0 and "Traceback" not in err, err[-3000:]
    assert _rows(out) == reference[:1] and not left
    counts = json.loads(stats.read_text())
    assert counts.get("dropped_client_backlog", 0) > 1000, counts  # the flood was there, and was held to its share
