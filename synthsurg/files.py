"""Atomic file writes: a file is either absent or complete, never half-written."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def tmp_path_for(path: Path) -> Path:
    """The temporary name a file is written under before its rename."""
    return path.with_name(f".{path.name}.partial")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    tmp = tmp_path_for(path)
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
