"""Procedural tissue texture: mottled mucosa, a vessel network, fat patches and blood staining.

Deterministic from the generator; returns sRGB uint8 (H, W, 3) in RGB order. Tileable is not
needed: the UVs of a patch span a few repeats and the pattern hides the seams.
"""

from __future__ import annotations

import cv2 as cv
import numpy as np


def fbm(rng: np.random.Generator, size: int, octaves: int = 6, base: int = 4) -> np.ndarray:
    """Fractal value noise in [0, 1]: octaves of upsampled random grids."""
    out = np.zeros((size, size), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = base * 2 ** o
        if cells > size:
            break
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        out += amp * cv.resize(grid, (size, size), interpolation=cv.INTER_CUBIC)
        total += amp
        amp *= 0.55
    out /= total
    return (out - out.min()) / max(float(out.max() - out.min()), 1e-6)


def vessels(rng: np.random.Generator, size: int, count: int) -> np.ndarray:
    """Branching, meandering vessel mask in [0, 1]."""
    mask = np.zeros((size, size), np.float32)
    stack = [(rng.uniform(0, size, 2), rng.uniform(0, 2 * np.pi), rng.uniform(2.0, 5.0) * size / 512, 0)
             for _ in range(count)]
    while stack:
        p, ang, width, depth = stack.pop()
        pts = [p.copy()]
        for _ in range(int(rng.integers(20, 60))):
            ang += rng.normal(0, 0.25)
            p = p + 6 * size / 512 * np.array([np.cos(ang), np.sin(ang)])
            pts.append(p.copy())
            if depth < 3 and rng.random() < 0.04:
                stack.append((p.copy(), ang + rng.choice([-1, 1]) * rng.uniform(0.4, 1.0), width * 0.65, depth + 1))
        cv.polylines(mask, [np.round(np.array(pts)).astype(np.int32)], False, 1.0,
                     thickness=max(1, int(round(width))), lineType=cv.LINE_AA)
    return cv.GaussianBlur(mask, (0, 0), 0.8 * size / 512 + 0.3)


def tissue_texture(rng: np.random.Generator, size: int = 512, n_vessels: int = 14) -> np.ndarray:
    base = np.array([0.72, 0.30, 0.27], np.float32)  # pink-red mucosa
    mottle = fbm(rng, size)
    fine = fbm(rng, size, octaves=3, base=64)
    img = base * (0.65 + 0.45 * mottle[..., None]) * (0.9 + 0.2 * fine[..., None])
    fat = np.clip((fbm(rng, size, octaves=4, base=3) - 0.62) * 6, 0, 1)[..., None]
    img = img * (1 - fat) + np.array([0.85, 0.70, 0.38], np.float32) * (0.8 + 0.2 * fine[..., None]) * fat
    blood = np.clip((fbm(rng, size, octaves=5, base=5) - 0.7) * 4, 0, 1)[..., None]
    img = img * (1 - 0.6 * blood) + np.array([0.35, 0.04, 0.04], np.float32) * 0.6 * blood
    v = vessels(rng, size, n_vessels)[..., None]
    img = img * (1 - 0.75 * v) + np.array([0.40, 0.06, 0.10], np.float32) * 0.75 * v
    return np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)
