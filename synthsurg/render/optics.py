"""Endoscope image formation after the render: lens distortion (remap of the ideal render) and
tone mapping to 8-bit sRGB."""

from __future__ import annotations

import cv2 as cv
import numpy as np

from synthsurg.world.rig import IdealView


def distort(ideal: np.ndarray, view: IdealView) -> np.ndarray:
    """Raw (distorted) view from the ideal pinhole render: each raw pixel samples its ray's ideal pixel."""
    if view.map_x is None:
        return ideal
    return cv.remap(ideal, view.map_x, view.map_y, cv.INTER_LINEAR, borderMode=cv.BORDER_REPLICATE)


def to_srgb8(linear_rgb: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """Linear RGB float -> sRGB uint8 (RGB order), clipped: saturation is what a sensor does too."""
    x = np.clip(linear_rgb * exposure, 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return (srgb * 255 + 0.5).astype(np.uint8)
