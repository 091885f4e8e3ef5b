"""Resident memory between videos: what a video freed goes back to the system.

glibc keeps freed blocks in the process (in the heap and in the arenas of the threads that freed them), so
without this a run's resident memory grows over its videos, in steps at the largest textures; measured over
50 mixed videos of 30 frames: peak 609 MB without, 560 MB with (`benchmarks/ab_main_job.py` for the main job).
"""

from __future__ import annotations

import ctypes
import functools


@functools.lru_cache(maxsize=1)
def _malloc_trim():
    """glibc's int malloc_trim(size_t pad), or None where the C library is not glibc."""
    try:
        trim = ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


def release_freed_memory() -> bool:
    """malloc_trim(0): hand the freed pages of every arena back to the system. False where the C library is
    not glibc (nothing is done there)."""
    trim = _malloc_trim()
    if trim is None:
        return False
    trim(0)
    return True
