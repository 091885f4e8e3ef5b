"""One seed -> independent, named numpy Generators (per video, per part), stable across runs."""

from __future__ import annotations

import zlib

import numpy as np


def child_rng(seed: int, *names: str | int) -> np.random.Generator:
    """A Generator for the part named by `names` (e.g. ("video", 3, "tissue")); same inputs, same stream."""
    key = [int(seed) & 0xFFFFFFFF] + [n if isinstance(n, int) else zlib.crc32(str(n).encode()) for n in names]
    return np.random.default_rng(np.random.SeedSequence(key))


def uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    lo, hi = lo_hi
    return float(lo if lo == hi else rng.uniform(lo, hi))
