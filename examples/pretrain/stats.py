"""Statistics of the contrasts: seeds from the between-seed spread, and a hierarchical bootstrap over
videos and seeds for differences of mean AJ (and for ratios of two such differences)."""

from __future__ import annotations

import math

import numpy as np

N_BOOT = 4000


def seeds_needed(sigma: float, delta: float = 0.02) -> int:
    """Seeds per arm to resolve a difference `delta` of two arms' means with between-seed SD `sigma`:
    n = ceil(15.7 sigma^2 / delta^2) (two-sided 5 %, 80 % power: 2 (1.96 + 0.84)^2 = 15.7)."""
    if delta <= 0:
        raise ValueError("delta must be positive")
    return max(1, math.ceil(15.7 * sigma ** 2 / delta ** 2))


def between_seed_sd(per_seed: np.ndarray) -> float:
    """SD (ddof 1) over seeds of the mean over videos; per_seed [S, V]. 0 for one seed."""
    m = np.asarray(per_seed, float).mean(axis=1)
    return float(np.std(m, ddof=1)) if len(m) > 1 else 0.0


def _resampled_means(a: np.ndarray, vid: np.ndarray, rng: np.random.Generator, n_boot: int) -> np.ndarray:
    """[n_boot] means of a [S, V] over resampled seeds (with replacement) and the videos vid [n_boot, V]."""
    s = a.shape[0]
    seeds = rng.integers(0, s, (n_boot, s))
    # mean over resampled seeds of each resampled video: a[seeds][:, :, vid] averaged
    per_video = a[seeds].mean(axis=1)  # [n_boot, V]: each bootstrap's seed-mean per video
    return np.take_along_axis(per_video, vid, axis=1).mean(axis=1)


def bootstrap(arms: list[np.ndarray], combine, n_boot: int = N_BOOT, seed: int = 0) -> tuple[float, float, float]:
    """(estimate, 2.5 %, 97.5 %) of combine(means of each arm): each arm [S_i, V] (AJ per seed and video,
    the same V videos in the same order); videos are resampled once per bootstrap and shared by every arm
    (the differences are paired by video), seeds independently per arm."""
    arms = [np.atleast_2d(np.asarray(a, float)) for a in arms]
    v = arms[0].shape[1]
    if any(a.shape[1] != v for a in arms):
        raise ValueError("every arm needs the same videos")
    rng = np.random.default_rng(seed)
    vid = rng.integers(0, v, (n_boot, v))
    boots = np.array([_resampled_means(a, vid, rng, n_boot) for a in arms])
    with np.errstate(divide="ignore", invalid="ignore"):
        est = float(combine(*[a.mean() for a in arms]))
    with np.errstate(divide="ignore", invalid="ignore"):
        vals = np.asarray(combine(*boots), float)
    if not np.isfinite(vals).any():  # e.g. a ratio whose denominator is always 0
        return est, math.nan, math.nan
    lo, hi = np.percentile(vals[np.isfinite(vals)], [2.5, 97.5])
    return est, float(lo), float(hi)


def difference(a: np.ndarray, b: np.ndarray, **kw) -> tuple[float, float, float]:
    """mean(a) - mean(b) with its 95 % hierarchical-bootstrap CI."""
    return bootstrap([a, b], lambda x, y: x - y, **kw)


def share(ss: np.ndarray, sup: np.ndarray, rnd: np.ndarray, **kw) -> tuple[float, float, float]:
    """(ss - rnd) / (sup - rnd): the share of the supervised gain that self-supervision recovers."""
    return bootstrap([ss, sup, rnd], lambda s, p, r: (s - r) / (p - r), **kw)
