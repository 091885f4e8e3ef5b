"""A gauze swab soaking up blood: where it lies on bleeding tissue its cotton turns red, and it stays red
once lifted. Image only: the stain moves no geometry, so no ground truth depends on it.

The stain is a map over the swab's own texture, SOAK_TEXELS a side (row i, column j at the swab grid's
rows and columns, as its uv runs): the most blood each texel has lain on since its pass began (while the
swab lay flat on the tissue), sampled every SOAK_STEP_S and at the time itself, spread a little by the
cotton's wicking. A pure function of time: the samples fall on fixed times, so the stain of a frame does
not depend on which frames came before. (The sample at the time itself is not kept: between two steps a
swab that sways while laid may show a texel more stain than at the next frame.)
"""

from __future__ import annotations

import cv2 as cv
import numpy as np

from synthsurg.world.texture import periodic_noise

SOAK_TEXELS = 64  # the stain map's texels a side (24 mm of swab: 0.375 mm a texel)
SOAK_STEP_S = 0.1  # how often the blood under a swab is sampled
WICK_TEXELS = 1.5  # the cotton spreads the stain by about this (a Gaussian's sigma)
BLOT = 2.0  # cotton under half-covered tissue is already soaked through (the stain saturates at 1 / BLOT)
# how readily each part of the cotton takes blood up (mean 1): the stain's edge is ragged, not a blurred disk
COTTON = 0.6 + 0.8 * periodic_noise(np.random.default_rng(0), SOAK_TEXELS, 1.5, 2).astype(np.float32)


def at_texels(grid_values: np.ndarray, grid: int, texels: int = SOAK_TEXELS) -> np.ndarray:
    """(texels * texels, k) per-vertex values of a grid x grid mesh ((grid * grid, k), row-major, its corners
    at uv 0 and 1), bilinear at the texel centres (row i at v = (i + 0.5) / texels, column j likewise)."""
    f = (np.arange(texels) + 0.5) / texels * (grid - 1)
    lo = np.minimum(f.astype(np.int64), grid - 2)
    w = f - lo
    g = grid_values.reshape(grid, grid, -1)
    rows = (1 - w)[:, None, None] * g[lo] + w[:, None, None] * g[lo + 1]  # (texels, grid, k)
    out = (1 - w)[None, :, None] * rows[:, lo] + w[None, :, None] * rows[:, lo + 1]
    return out.reshape(texels * texels, -1)


def soak_sample(vertices_mm: np.ndarray, grid: int, laid: bool, rest_xy, coverage_at) -> np.ndarray:
    """(SOAK_TEXELS, SOAK_TEXELS) float32: the blood under each texel of a swab now, if it is laid flat on the
    tissue (zero while it hangs from the pinch: the drape slides a half-laid swab's lying part outwards as it
    unfolds, which would smear the stain over the tissue it passed).

    vertices_mm: the swab's (grid * grid, 3) vertices now; rest_xy(x, y): (n, 2) rest points of the tissue now
    at (x, y); coverage_at(x, y): blood over rest points."""
    if not laid:
        return np.zeros((SOAK_TEXELS, SOAK_TEXELS), np.float32)
    rest = at_texels(rest_xy(vertices_mm[:, 0], vertices_mm[:, 1]), grid)
    return coverage_at(rest[:, 0], rest[:, 1]).astype(np.float32).reshape(SOAK_TEXELS, SOAK_TEXELS)


def stain(samples: list[np.ndarray]) -> np.ndarray:
    """The soak map from a swab's samples: the most blood each texel lay on, wicked into the cotton around it
    and taken up as readily as the cotton there does (COTTON)."""
    if not samples:
        return np.zeros((SOAK_TEXELS, SOAK_TEXELS), np.float32)
    most = np.max(samples, axis=0)
    wicked = cv.GaussianBlur(most, (0, 0), WICK_TEXELS, borderType=cv.BORDER_REPLICATE)
    return np.clip(BLOT * COTTON * wicked, 0, 1)


def sample_steps(start_s: float, end_s: float, t_s: float) -> np.ndarray:
    """The sample indices k (at start_s + k SOAK_STEP_S) of a pass from start_s to end_s, up to t_s."""
    last = min(t_s, end_s)
    if last < start_s:
        return np.zeros(0, np.int64)
    return np.arange(int(np.floor((last - start_s) / SOAK_STEP_S + 1e-9)) + 1)
