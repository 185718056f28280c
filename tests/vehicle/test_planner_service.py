"""The planner service over Zenoh (loopback): its answers are the in-ego model's; forged,
malformed and replayed messages are dropped and counted on both sides; a rogue queryable cannot
answer; a query for another model is refused with a clear error; and VLM episodes run with the
service give byte-identical episodes.csv files and study rows to episodes with the in-ego model."""
import csv
import json
import threading
import time

import numpy as np
import pytest
from conftest import ROOT, run_cli

from react_cosim import scenario
from react_cosim.orchestrate import service as orch_service
from react_cosim.orchestrate.compose import resolve_planners
from react_cosim.orchestrate.options import RunOptions
from react_cosim.orchestrate.run import run
from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.vlm import client
from react_cosim.vehicle.vlm.paths import shipped_model_dir, weights_sha256
from react_cosim.wire import keys, planner_wire, zsession

SCENARIO = "intersection_crash_just_past_t_junction_exit"


def _queries(n: int) -> list:
    rng = np.random.default_rng(3)
    return [(f"ego speed {i}.0 m/s; alert: crash ahead {20 + i} m", rng.integers(0, 256, (2, 64, 64, 3), dtype=np.uint8))
            for i in range(n)]


@pytest.fixture(scope="module")
def service():
    """A service in this process (one batching worker thread), on a free loopback port."""
    from react_cosim.vehicle.vlm.service import PlannerService

    info = client.new_service(f"tcp/127.0.0.1:{zsession.free_port()}")
    svc = PlannerService(VlmSettings(), max_batch=4, max_wait_ms=2.0)
    session = zsession.open_session(listen=[info.endpoint])
    stop = threading.Event()
    ready = threading.Event()
    t = threading.Thread(target=svc.serve, args=(session, info, stop, ready.set), daemon=True)
    t.start()
    assert ready.wait(30)
    yield svc, info
    stop.set()
    t.join(10)
    zsession.close_all(session, [])


def _want(sha: str | None = None) -> dict:
    return client.want_of(VlmSettings(), 6, sha or weights_sha256(shipped_model_dir()))


def test_answers_are_the_in_ego_models_and_forgeries_are_dropped(service, monkeypatch):
    from react_cosim.vehicle.vlm import model as vm

    svc, info = service
    own = vm.get_runner(VlmSettings())
    # a rogue queryable on the service's key, which the client reaches too, answers every query with
    # junk and with an answer signed by another secret
    rogue_at = f"tcp/127.0.0.1:{zsession.free_port()}"
    rogue = zsession.open_session(listen=[rogue_at])
    fake_secret = bytes(32)
    ask = {}

    def rogue_reply(query):
        c = ask["client"]
        q = planner_wire.Query(c.client_id, c.epoch, c.seq, "", np.zeros((2, 1, 1, 3), np.uint8), {})
        query.reply(query.key_expr, b"junk")
        query.reply(query.key_expr, planner_wire.encode_answer(fake_secret, info.service_id, q, "dW: stop", 3, {}))

    rq = rogue.declare_queryable(keys.planner_query(info.service_id), rogue_reply)
    before = client.drop_counts()
    c = ask["client"] = client.ServiceClient(info, _want(), ready_wait_s=30, connect=[info.endpoint, rogue_at])
    monkeypatch.setitem(client._CLIENTS, ("rogue test", ""), c)  # as get_client keeps it: runs report its drops
    time.sleep(0.5)  # the rogue's queryable is known to the client's session
    try:
        for prompt, bev in _queries(5):
            text, n, _ = c.generate(prompt, bev)
            assert (text, n) == own.generate(prompt, bev)[:2]
            assert text != "dW: stop"
    finally:
        rq.undeclare()
        zsession.close_all(rogue, [])
    assert c.dropped["malformed"] >= 5 and c.dropped["unauthenticated"] >= 5
    reported = client.drops_since(before)  # what a run's or a study's summary.json gets
    assert reported == dict(sorted(c.dropped.items())) and list(reported) == ["malformed", "unauthenticated"]
    assert c.served_by["model_sha256"] == weights_sha256(shipped_model_dir()) and c.served_by["device"].startswith("cpu")
    # queries: forged (another secret), malformed, and a replay of an answered one get no answer
    probe = zsession.open_session(connect=[info.endpoint])
    try:
        key = keys.planner_query(info.service_id)
        prompt, bev = _queries(1)[0]
        forged = planner_wire.encode_query(fake_secret, info.service_id, "mallory", 1, 1, prompt, bev, _want())
        before = dict(svc.stats)
        assert zsession.ask(probe, key, forged, 5.0) == []
        assert zsession.ask(probe, key, b"\x00\x00\x00\x05{}", 5.0) == []
        good = planner_wire.encode_query(info.secret, info.service_id, "probe", 1, 1, prompt, bev, _want())
        assert len(zsession.ask(probe, key, good, 30.0)) == 1
        assert zsession.ask(probe, key, good, 5.0) == []  # the same query again: a replay
    finally:
        zsession.close_all(probe, [])
    for reason in ("dropped_unauthenticated", "dropped_malformed", "dropped_replayed"):
        assert svc.stats[reason] == before.get(reason, 0) + 1, (reason, svc.stats)


def test_a_query_for_another_model_is_refused_with_a_clear_error(service):
    _, info = service
    c = client.ServiceClient(info, _want("0" * 64), ready_wait_s=30)
    prompt, bev = _queries(1)[0]
    with pytest.raises(client.PlannerServiceError, match="expects model_sha256"):
        c.generate(prompt, bev)


def test_a_service_that_is_not_there_fails_fast_naming_it():
    info = client.new_service(f"tcp/127.0.0.1:{zsession.free_port()}")
    with pytest.raises(client.PlannerServiceError, match="did not become ready"):
        client.ServiceClient(info, _want(), ready_wait_s=1.0)


def test_planner_server_bad_input_is_one_line(tmp_path):
    loose = tmp_path / "loose.service"
    loose.write_text(client.new_service("tcp/127.0.0.1:7450").to_json())
    loose.chmod(0o644)
    r = run_cli("planner-server", "--service-file", loose, timeout=60)
    assert r.returncode == 2 and "readable by others" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("planner-server", "--service-file", tmp_path / "new.service", "--listen", "tcp/10.1.2.3:7450", timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "10.1.2.3" in r.stderr
    r = run_cli("planner-server", "--service-file", tmp_path / "x.service", "--model", tmp_path / "none", timeout=60)
    assert r.returncode == 2 and "does not exist" in r.stderr
    r = run_cli("planner-server", "--dtype", "int8", timeout=60)
    assert r.returncode == 2 and "int8" in r.stderr
    import torch

    if not torch.cuda.is_available():  # a GPU host runs it instead; never required
        r = run_cli("planner-server", "--service-file", tmp_path / "c.service", "--device", "cuda", timeout=120)
        assert r.returncode == 2 and "sees no CUDA GPU" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_episodes_with_the_service_are_byte_identical_to_the_in_ego_model(tmp_path):
    """In-process episodes (run) and a study with many episodes in flight (so that batches fill)."""
    from react_cosim.report.results import text_row
    from react_cosim.study import run as study_run
    from react_cosim.study import spec
    from react_cosim.study.db import ResultsDB

    sc = scenario.load(ROOT / "scenarios" / f"{SCENARIO}.yaml")
    run(RunOptions(sc, range(0, 2), tmp_path / "own", planner="vlm", quiet=True))
    vlm = orch_service.service_vlm(orch_service.vlm_settings(resolve_planners(sc, "vlm", None, None)))
    with orch_service.planner_service("start", vlm, 8, True) as line:
        assert line.startswith("ready ")
        run(RunOptions(sc, range(0, 2), tmp_path / "served", planner="vlm", quiet=True))
    own, served = ((tmp_path / d / "episodes.csv").read_bytes() for d in ("own", "served"))
    assert own == served
    assert json.loads((tmp_path / "served" / "summary.json").read_text())["planner_answers_dropped"] == {}
    assert len(list(csv.DictReader(own.decode().splitlines()))) == 2
    st_file = tmp_path / "study.yaml"
    st_file.write_text(f'version: 1\nname: served\nscenarios: [{SCENARIO}]\nseeds: "0:4"\nplanners: [vlm]\n')
    st = spec.load(st_file)
    study_run.run(st, tmp_path / "s_own", jobs=2, quiet=True)
    study_run.run(st, tmp_path / "s_served", jobs=4, quiet=True, planner_service="start", planner_max_batch=4)
    rows = []
    for name in ("s_own", "s_served"):
        db = ResultsDB(tmp_path / name, [])
        rows.append(db.rows())
        db.close()
    assert rows[0] == rows[1] and len(rows[0]) == 4
    assert json.loads((tmp_path / "s_served" / "summary.json").read_text())["planner_answers_dropped"] == {}
    want = list(csv.DictReader(own.decode().splitlines()))
    got = [r for r in rows[0] if r["seed"] in (0, 1, "0", "1")]
    assert [text_row(r, want[0]) for r in got] == want
