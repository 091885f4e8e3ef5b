"""Boxes from the 2.5 mm sphere, as SurgT's labelling tool makes them.

The tool projects a sphere of radius r around the keypoint into each rectified view (an ellipse),
rasterises that ellipse's outline with integer centre and axes, takes the outline's bounding
rectangle, and re-centres a box with the rectangle's even-rounded-down size on the labelled point:
box = (u - w//2, v - h//2, 2 (w//2), 2 (h//2)), integers. We do the same from the exact point
(rounded to the pixel a labeller would click); the outline is rasterised on a canvas of its own,
so, unlike in the tool, a box near the border is not shrunk by the image edge.
"""

from __future__ import annotations

import math

import cv2 as cv
import numpy as np


def sphere_dual_quadric(centre: np.ndarray, radius: float) -> np.ndarray:
    """Q* of a sphere: planes tangent to it satisfy p^T Q* p = 0."""
    c = np.asarray(centre, np.float64).reshape(3)
    q = np.empty((4, 4))
    q[:3, :3] = radius ** 2 * np.eye(3) - np.outer(c, c)
    q[:3, 3] = q[3, :3] = -c
    q[3, 3] = -1.0
    return q


def projected_ellipse(p: np.ndarray, centre: np.ndarray, radius: float) -> tuple[float, float, float, float, float]:
    """Outline of a sphere through a 3x4 projection: (cx, cy, semi-axis 1, semi-axis 2, angle of axis 1 in deg)."""
    c_dual = p @ sphere_dual_quadric(centre, radius) @ p.T  # dual conic of the outline
    conic = np.linalg.inv(c_dual)
    m = conic[:2, :2]
    x0 = -np.linalg.solve(m, conic[:2, 2])
    f0 = conic[2, 2] + conic[:2, 2] @ x0  # conic value at the centre: (x - x0)^T m (x - x0) = -f0
    lam, vec = np.linalg.eigh(m)
    if not (lam[0] * lam[1] > 0 and -f0 / lam[0] > 0):
        raise ValueError("the sphere does not project to an ellipse (is it in front of the camera?)")
    a1, a2 = math.sqrt(-f0 / lam[0]), math.sqrt(-f0 / lam[1])
    angle = math.degrees(math.atan2(vec[1, 0], vec[0, 0]))
    return float(x0[0]), float(x0[1]), a1, a2, angle


def outline_size_px(ellipse: tuple[float, float, float, float, float]) -> tuple[int, int]:
    """Width and height of the bounding rectangle of the rasterised outline (integer centre and axes)."""
    _, _, a1, a2, angle = ellipse
    ax = (int(round(a1)), int(round(a2)))
    pad = max(ax) + 3
    canvas = np.zeros((2 * pad + 1, 2 * pad + 1), np.uint8)
    cv.ellipse(canvas, (pad, pad), ax, angle, 0, 360, 255, 1)
    _, _, w, h = cv.boundingRect(cv.findNonZero(canvas))
    return int(w), int(h)


def labelling_box(p: np.ndarray, point_rect_mm: np.ndarray, uv: tuple[float, float], radius_mm: float) -> tuple[int, int, int, int]:
    """Integer (u, v, w, h) box of the sphere around a point, centred on its pixel as the tool does."""
    w, h = outline_size_px(projected_ellipse(p, point_rect_mm, radius_mm))
    hw, hh = w // 2, h // 2
    u, v = int(round(uv[0])), int(round(uv[1]))
    return (u - hw, v - hh, 2 * hw, 2 * hh)
