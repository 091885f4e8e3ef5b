"""Atomic file and folder writes: a file or folder is either absent or complete, never half-written.

Temporary names are unique (tempfile in the target's folder, then os.replace and an fsync of the folder), so
two processes writing the same target never collide; a killed writer leaves only a `.NAME.*.partial` behind,
which the next writer of that target removes (remove_stale).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


def fsync_folder(folder: Path) -> None:
    """Make a rename inside `folder` durable: until its directory entry is on disk, a power cut can undo it."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def replace(src: Path, dst: Path) -> None:
    """os.replace, then the folder fsynced."""
    os.replace(src, dst)
    fsync_folder(Path(dst).parent)


def partial_prefix(path: Path) -> str:
    """Temporary names for `path` start with this (and end with .partial, or .partial.SUFFIX)."""
    return f".{Path(path).name}."


def temp_file(path: Path, suffix: str = "") -> Path:
    """A new, empty, uniquely named temporary file beside `path` (suffix: e.g. `.yaml` for a writer that
    picks its format by the name)."""
    fd, name = tempfile.mkstemp(prefix=partial_prefix(path), suffix=".partial" + suffix, dir=Path(path).parent)
    os.close(fd)
    return Path(name)


@contextmanager
def replacing(path: Path, suffix: str = "") -> Iterator[Path]:
    """Write to the yielded temporary path; it replaces `path` only if the block succeeds."""
    tmp = temp_file(path, suffix)
    try:
        yield tmp
        replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    with replacing(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def stale_partials(path: Path) -> list[Path]:
    """Temporary files and folders left for `path` by writers that were killed."""
    path = Path(path)
    prefix = partial_prefix(path)
    return sorted(p for p in path.parent.glob(prefix + "*")
                  if p.name[len(prefix):].startswith("partial") or ".partial" in p.name[len(prefix):])


def remove_stale(path: Path) -> None:
    """Remove what killed writers of `path` left (stale_partials)."""
    for old in stale_partials(path):
        shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink(missing_ok=True)


@contextmanager
def atomic_folder(final: Path) -> Iterator[Path]:
    """Fill the yielded temporary folder; it is renamed to `final` only if the block succeeds, and
    removed otherwise. Leftovers of killed earlier attempts at `final` are removed first."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(final)
    tmp = Path(tempfile.mkdtemp(prefix=partial_prefix(final), suffix=".partial", dir=final.parent))
    try:
        yield tmp
        replace(tmp, final)  # atomic; fails if a complete `final` is already there
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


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
    with replacing(path) as tmp, NpzStream(tmp) as z:
        z.write(arrays)


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
