"""Ed25519 keys and signatures for hazard alerts (``cryptography`` package).

An RSU's signing key is 32 random bytes drawn for each run (``react_cosim.sim.setup.rsu_key_seed``)
unless the scenario gives a PEM ``key_file``; results never depend on the key, only on which alerts
verify. ``derive_private_seed`` makes a key from a label, for the sim's own rogue transmitters
(attackers) and for tests and benchmarks, never for a real RSU. Verification never raises: it
returns False for any bad key or signature.
"""
from __future__ import annotations

import hashlib

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from react_cosim.scenario.keyfile import load_private_key_file as load_private_key_file  # re-exported


def derive_private_seed(label: str) -> bytes:
    """32-byte private key seed from a label: reproducible keys for attackers, tests and benchmarks
    (an RSU's default key is random per run, see the module docstring)."""
    return hashlib.sha256(("react-cosim rsu key:" + label).encode("utf-8")).digest()


def private_key(seed: bytes) -> Ed25519PrivateKey:
    """The Ed25519 private key of a 32-byte seed."""
    return Ed25519PrivateKey.from_private_bytes(seed)


def private_seed_of(key: Ed25519PrivateKey) -> bytes:
    """The raw 32-byte seed of a private key (the inverse of ``private_key``)."""
    return key.private_bytes(serialization.Encoding.Raw, serialization.PrivateFormat.Raw,
                             serialization.NoEncryption())


def public_hex(key: Ed25519PrivateKey) -> str:
    """Raw public key as hex (64 characters)."""
    return key.public_key().public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw).hex()


def public_key(hex_key: str) -> Ed25519PublicKey:
    """An Ed25519 public key from its raw hex form (64 characters)."""
    return Ed25519PublicKey.from_public_bytes(bytes.fromhex(hex_key))


def sign(key: Ed25519PrivateKey, data: bytes) -> bytes:
    """The 64-byte Ed25519 signature of ``data``."""
    return key.sign(data)


def verify(pub: Ed25519PublicKey, signature: bytes, data: bytes) -> bool:
    """Whether ``signature`` is valid for ``data`` under ``pub`` (False, never an exception, when not)."""
    try:
        pub.verify(signature, data)
        return True
    except (InvalidSignature, ValueError, TypeError):
        return False
