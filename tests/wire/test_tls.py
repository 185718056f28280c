"""Zenoh's own TLS with mutual authentication, on loopback, with certificates made here."""
import time

import pytest
from pki import make_pki as _pki

from react_cosim.wire import zsession
from react_cosim.wire.endpoints import SessionError, TlsFiles

pytestmark = pytest.mark.zenoh


def _received(listener, connector_tls, endpoint, wait_s):
    """Whether a message published by a peer connecting with ``connector_tls`` reaches the listener."""
    inbox = zsession.Inbox(listener, "react/tls/test")
    peer = zsession.open_session(connect=[endpoint], tls=connector_tls)
    out = zsession.Outbox(peer, "react/tls/test")
    try:
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            out.put(b"hello")
            if inbox.get(0.2) == b"hello":
                return True
        return False
    finally:
        zsession.close_all(peer, [out])
        inbox.close()


def test_mutual_tls_admits_a_certified_peer_and_refuses_another(tmp_path):
    ours, theirs = _pki(tmp_path, "ours"), _pki(tmp_path, "theirs")
    endpoint = f"tls/localhost:{zsession.free_port()}"
    listener = zsession.open_session(listen=[endpoint], tls=ours)
    try:
        assert _received(listener, ours, endpoint, 15.0)
        assert not _received(listener, TlsFiles(ours.ca, theirs.cert, theirs.key), endpoint, 3.0)
    finally:
        zsession.close_all(listener, [])


def test_a_tls_endpoint_without_certificates_is_a_clean_error():
    with pytest.raises(SessionError, match="needs --tls-ca"):
        zsession.open_session(listen=[f"tls/localhost:{zsession.free_port()}"])


@pytest.mark.sumo
def test_a_run_over_mutual_tls_gives_the_in_process_rows(tmp_path):
    import subprocess
    import sys

    from conftest import ROOT

    t = _pki(tmp_path, "run")
    scen = "intersection_crash_just_past_t_junction_exit"
    common = [sys.executable, "-m", "react_cosim.cli", "run", scen, "--seeds", "0:1", "--planner", "rule", "--quiet"]
    ref = subprocess.run(common + ["--in-process", "--out", str(tmp_path / "ref")], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    tls = subprocess.run(common + ["--out", str(tmp_path / "tls"), "--zenoh-endpoint", f"tls/localhost:{zsession.free_port()}",
                                   "--tls-ca", t.ca, "--tls-cert", t.cert, "--tls-key", t.key], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0 and tls.returncode == 0, tls.stderr[-2000:]
    assert (tmp_path / "tls" / "episodes.csv").read_bytes() == (tmp_path / "ref" / "episodes.csv").read_bytes()
