"""Texture charts: an organ's own texture coordinates (mm at the texture's scale), so that its texture keeps
its scale down a steep flank, which the bed's planar map from above stretches into streaks there; the charts
of a video stacked in one atlas (`stack`), and the way back from an atlas texel to the rest surface
(`rest_points`), through which the renderer lays the blood map (a map over the rest x, y) onto the organs.
"""

from __future__ import annotations

import cv2 as cv
import numpy as np

DOME_ANGLES = 720  # a dome chart's table of directions (a quarter degree apart)
SUBPIXEL_BITS = 8  # the rasteriser's fixed-point precision
REST_CHUNK = 1 << 16  # atlas texels interpolated at once


def tube_chart_mm(rings_mm: np.ndarray, radius_mm: float) -> np.ndarray:
    """(n * k, 2) chart coordinates of a tube's rings ((n, k, 3), ring-major, sector j at angle 2 pi j / k from
    the horizontal side, counter-clockwise over the top): along, the arc length of the rings' centre line;
    around, the nominal radius times the angle from the bottom, where the tube is sunk into what it lies on
    and the chart's seam cannot be seen. (Each ring's own radius would shear the chart wherever the radius
    changes, at a fold or a rounded end; the nominal one stretches it there instead, by the radius's change.)"""
    n, k = rings_mm.shape[:2]
    centres = rings_mm.mean(axis=1)
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centres, axis=0), axis=1))])
    around = np.mod(2 * np.pi * np.arange(k) / k + np.pi / 2, 2 * np.pi) * radius_mm
    return np.column_stack([np.repeat(along, k), np.tile(around, n)])


def dome_chart_mm(xy_mm: np.ndarray, centre_mm, footprint_mm, height_mm, n: int = 256) -> np.ndarray:
    """(len(xy_mm), 2) azimuthal equidistant chart coordinates of points on a dome over a footprint around
    centre_mm: the direction from the centre times the arc length from the centre up and over the dome to the
    point (where the dome is flat, the planar map itself; down its steep rim, no stretch along the slope).
    footprint_mm(angle): the footprint's radius that way; height_mm(x, y): the dome's height (of arrays).
    The arc lengths are tabled per direction (the nearest of DOME_ANGLES) at n radial fractions, densest at
    the rim, where a dome's side is steepest."""
    centre = np.asarray(centre_mm, np.float64)
    angles = -np.pi + 2 * np.pi * np.arange(DOME_ANGLES) / DOME_ANGLES
    radius = np.asarray(footprint_mm(angles), np.float64)
    fraction = np.sin(0.5 * np.pi * np.arange(n) / (n - 1)) * (1 - 1e-9)
    r = radius[:, None] * fraction[None, :]
    z = height_mm(centre[0] + r * np.cos(angles)[:, None], centre[1] + r * np.sin(angles)[:, None])
    step = np.hypot(np.diff(r, axis=1), np.diff(z, axis=1))
    arc = np.concatenate([np.zeros((DOME_ANGLES, 1)), np.cumsum(step, axis=1)], axis=1)
    d = np.asarray(xy_mm, np.float64) - centre
    angle = np.arctan2(d[:, 1], d[:, 0])
    way = np.rint((angle + np.pi) / (2 * np.pi) * DOME_ANGLES).astype(np.int64) % DOME_ANGLES
    f = np.hypot(d[:, 0], d[:, 1]) / radius[way]
    j = np.interp(f, fraction, np.arange(n, dtype=np.float64))
    j0 = np.minimum(j.astype(np.int64), n - 2)
    beyond = np.maximum(f - fraction[-1], 0) * radius[way]  # past the rim (a sheet draped beyond it): flat
    length = (1 - (j - j0)) * arc[way, j0] + (j - j0) * arc[way, j0 + 1] + beyond
    return length[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])


STACK_GAP_MM = 1.0  # between two charts in the atlas: at blood texels up to 0.5 mm, a bilinear look-up at one's
# edge does not reach the next


def stack(charts_mm: list[np.ndarray]) -> list[np.ndarray]:
    """Each chart's offset in the atlas (chart coordinates + offset = atlas mm): one on top of the other,
    STACK_GAP_MM apart, each from 0 along the atlas's width."""
    out, top = [], 0.0
    for c in charts_mm:
        lo, hi = c.min(axis=0), c.max(axis=0)
        out.append(np.array([-lo[0], top - lo[1]]))
        top += hi[1] - lo[1] + STACK_GAP_MM
    return out


def rest_points(atlas_mm: np.ndarray, rest_mm: np.ndarray, faces: np.ndarray, texel_mm: float,
                shape: tuple[int, int]) -> np.ndarray:
    """(h, w, 2) the rest (x, y) at the centre of each texel of an atlas (texel (i, j) centred at atlas mm
    ((j + 0.5), (i + 0.5)) texel_mm), NaN where no face covers it: the faces are rasterised in the atlas by
    their vertices' atlas coordinates, and each covered texel interpolates its face's rest points (rest_mm:
    (n, 3)) barycentrically. Faces stretched over the atlas (a chart's seam: an edge 4 times longer in the
    atlas than on the rest surface) and faces without area there (a tube's end cap, all at one `along`) are
    left out."""
    h, w = shape
    p, q = atlas_mm[faces] / texel_mm - 0.5, rest_mm[faces]  # (M, 3, 2) in texel units, and (M, 3, 3) at rest
    atlas_edge = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).max(axis=1) * texel_mm
    rest_edge = np.linalg.norm(q - np.roll(q, 1, axis=1), axis=2).max(axis=1)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    ids = np.full((h, w), -1, np.int32)
    fixed = np.rint(p * (1 << SUBPIXEL_BITS)).astype(np.int32)
    for f in np.flatnonzero((atlas_edge <= 4 * np.maximum(rest_edge, 1e-9)) & (area > 1e-6)):
        cv.fillConvexPoly(ids, fixed[f], int(f), lineType=cv.LINE_8, shift=SUBPIXEL_BITS)
    out = np.full((h, w, 2), np.nan)
    covered = np.flatnonzero(ids >= 0)
    for start in range(0, len(covered), REST_CHUNK):  # in chunks: a large atlas's temporaries stay small
        i, j = np.divmod(covered[start:start + REST_CHUNK], w)
        f = ids[i, j]
        a, b, c = p[f, 0], p[f, 1], p[f, 2]
        e1, e2, x = b - a, c - a, np.column_stack([j, i]) - a
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        u = (x[:, 0] * e2[:, 1] - x[:, 1] * e2[:, 0]) / det
        v = (e1[:, 0] * x[:, 1] - e1[:, 1] * x[:, 0]) / det
        out[i, j] = ((1 - u - v)[:, None] * q[f, 0] + u[:, None] * q[f, 1] + v[:, None] * q[f, 2])[:, :2]
    return out
