"""Zenoh's own TLS with mutual authentication, on loopback, with certificates made here."""
import datetime as dt
import time

import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from react_cosim.wire import zsession
from react_cosim.wire.endpoints import SessionError, TlsFiles

pytestmark = pytest.mark.zenoh


def _name(cn):
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _pki(folder, tag):
    """A CA and one certificate for localhost signed by it; returns TlsFiles."""
    now = dt.datetime.now(dt.timezone.utc)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder().subject_name(_name(f"{tag} CA")).issuer_name(_name(f"{tag} CA"))
          .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
          .not_valid_before(now - dt.timedelta(minutes=5)).not_valid_after(now + dt.timedelta(days=1))
          .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                                       key_encipherment=False, data_encipherment=False, key_agreement=False,
                                       encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    key = ec.generate_private_key(ec.SECP256R1())
    import ipaddress
    cert = (x509.CertificateBuilder().subject_name(_name("localhost")).issuer_name(ca.subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - dt.timedelta(minutes=5)).not_valid_after(now + dt.timedelta(days=1))
            .add_extension(x509.SubjectAlternativeName([x509.DNSName("localhost"),
                                                        x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), critical=False)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .sign(ca_key, hashes.SHA256()))
    paths = {n: folder / f"{tag}_{n}.pem" for n in ("ca", "cert", "key")}
    paths["ca"].write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    paths["cert"].write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    paths["key"].write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                               serialization.NoEncryption()))
    return TlsFiles(str(paths["ca"]), str(paths["cert"]), str(paths["key"]))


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
