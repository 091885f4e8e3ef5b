"""Endoscope image formation after the render: lens distortion, a remap of the ideal render into the
raw view (the tone mapping to 8-bit sRGB runs in the renderer)."""

from __future__ import annotations

import cv2 as cv
import numpy as np

from synthsurg.world.rig import IdealView


def distort(ideal: np.ndarray, view: IdealView) -> np.ndarray:
    """Raw (distorted) view from the ideal pinhole render: each raw pixel samples its ray's ideal pixel."""
    if view.map_x is None:
        return ideal
    return cv.remap(ideal, view.map_x, view.map_y, cv.INTER_LINEAR, borderMode=cv.BORDER_REPLICATE)
