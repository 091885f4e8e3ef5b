"""Electrocautery smoke: a haze of smooth blobs drifting over the view, part of the simulated world. The
renderer composites it into the images (render.optics) and the truth reads it at the keypoints (a keypoint
behind dense haze is difficult), from the same seeded generator."""

from __future__ import annotations

import numpy as np


def smoke_density(x: np.ndarray, y: np.ndarray, t_s: float, seed_rng: np.random.Generator) -> np.ndarray:
    """Haze density in [0, 1] at image positions given as fractions of the width and height: the share of
    light a haze of smooth drifting blobs (their sum the optical depth) scatters, 1 - exp(-depth)."""
    out = np.zeros(np.broadcast(x, y).shape, np.float32)
    for _ in range(6):
        cx, cy, vx, vy = seed_rng.uniform(0, 1, 2).tolist() + seed_rng.uniform(-0.08, 0.08, 2).tolist()
        rad = seed_rng.uniform(0.15, 0.4)
        bx = (cx + vx * t_s) % 1.4 - 0.2
        by = (cy + vy * t_s) % 1.4 - 0.2
        out += np.exp(-(x - bx) ** 2 / (2 * rad ** 2)) * np.exp(-(y - by) ** 2 / (2 * rad ** 2))  # separable
    return (1 - np.exp(-out)).astype(np.float32)
