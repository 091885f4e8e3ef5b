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


class NpzStream:
    """A compressed .npz written one array at a time (np.load reads it lazily), with fixed zip timestamps
    so equal arrays give equal bytes. Used inside a folder that is renamed when complete."""

    def __init__(self, path: Path):
        import zipfile

        self._zip = zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1)

    def add(self, name: str, array) -> None:
        import io
        import zipfile

        import numpy as np

        data = io.BytesIO()
        np.lib.format.write_array(data, np.asarray(array, order="C"), allow_pickle=False)
        info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
        info.compress_type = zipfile.ZIP_DEFLATED
        self._zip.writestr(info, data.getvalue(), compresslevel=1)

    def write(self, arrays: dict) -> None:
        for name, array in arrays.items():
            self.add(name, array)

    def close(self) -> None:
        self._zip.close()

    def __enter__(self) -> "NpzStream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_npz(path: Path, arrays: dict) -> None:
    """A compressed, deterministic .npz (see NpzStream), written atomically."""
    path = Path(path)
    tmp = tmp_path_for(path)
    with NpzStream(tmp) as z:
        z.write(arrays)
    os.replace(tmp, path)
