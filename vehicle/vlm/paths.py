"""Where VLM model directories are found. Pure: never downloads (the machines are offline)."""
from __future__ import annotations

import functools
import hashlib
import re
from pathlib import Path


class ModelError(RuntimeError):
    """A model directory is missing, incomplete or not a SmolVLM-architecture model."""


def shipped_model_dir() -> Path:
    """The shipped task model ``react-tiny`` inside the package."""
    return Path(__file__).resolve().parent / "models" / "react-tiny"


def resolve_model_dir(name: str) -> Path:
    """A local model directory ('' = the shipped model), or a ModelError that says why not."""
    path = Path(name).expanduser() if name else shipped_model_dir()
    if path.is_dir():
        if not (path / "config.json").is_file():
            raise ModelError(f"{path}: not a model directory (no config.json)")
        return path
    if re.fullmatch(r"[\w.-]+/[\w.-]+", name or "") and not path.exists():
        raise ModelError(f"'{name}' looks like a Hugging Face hub name, but models are never downloaded here "
                         f"(offline). Download it elsewhere and pass its local directory, e.g. --vlm-model ./SmolVLM2-500M")
    raise ModelError(f"model directory '{path}' does not exist")


WEIGHT_FILES = ("*.safetensors", "*.bin", "*.pt")


def weights_sha256(model_dir: Path) -> str:
    """SHA-256 of each weights file of a model directory (``*.safetensors``, ``*.bin``, ``*.pt``),
    in name order, joined by commas; computed once per file version (path, size, mtime)."""
    files = sorted({p for pattern in WEIGHT_FILES for p in Path(model_dir).glob(pattern)})
    if not files:
        raise ModelError(f"{model_dir}: no weights file ({', '.join(WEIGHT_FILES)})")
    return ",".join(_file_sha256(str(p), p.stat().st_size, p.stat().st_mtime_ns) for p in files)


@functools.lru_cache(maxsize=64)
def _file_sha256(path: str, size: int, mtime_ns: int) -> str:
    """SHA-256 of a file (``size`` and ``mtime_ns`` key the cache)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
