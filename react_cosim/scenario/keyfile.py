"""Reading an RSU's Ed25519 signing key from a PEM file (``rsus[i].key_file``). Pure (cryptography).

Used by scenario validation, so that a file that is not such a key is reported by ``validate``,
and by the sim when it hands the key to its RSU.
"""
from __future__ import annotations

from pathlib import Path

from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

MAX_KEY_FILE_BYTES = 16384


def load_private_key_file(path: str | Path) -> Ed25519PrivateKey:
    """An Ed25519 private key from an unencrypted PEM file (raise ValueError saying what is wrong)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_KEY_FILE_BYTES + 1)
        if len(data) > MAX_KEY_FILE_BYTES:
            raise ValueError(f"larger than {MAX_KEY_FILE_BYTES} bytes")
        key = serialization.load_pem_private_key(data, password=None)
    except Exception as exc:  # noqa: BLE001 - OSError, ValueError, TypeError, UnsupportedAlgorithm: all one answer
        raise ValueError(f"cannot read an Ed25519 private key (unencrypted PEM) from {path}: "
                         f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise ValueError(f"{path} holds a private key, but not an Ed25519 one")
    return key
