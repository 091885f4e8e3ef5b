"""The tissue faces a video's cameras can show: the renderer builds only those.

Mitsuba rebuilds the whole scene's acceleration structure whenever a shape moves, at a cost in
proportion to its triangles, and the tissue moves in every frame. Much of the bed lies outside the view
all video long (most of it for the static close scope of beating-heart), so leaving it out of the scene
changes no ray cast into a view: not the truth's, and not the image's.

A face is kept when one of its vertices, where it is in some frame (and sub-frame, with motion blur),
projects inside either ideal view grown on each side by MARGIN of its larger side. The margin covers the
sphere patches (2.5 mm) the truth casts rays to around a keypoint at the image's edge, and triangles
(about 1 mm), far smaller than it at the scopes' distances. A ray outside every view may meet only part of the
scene, so the truth counts an occlusion only for a camera that has the point in view (truth.labels).
"""

from __future__ import annotations

import numpy as np

from synthsurg.world.rig import IdealView
from synthsurg.world.timeline import World, subframe_offsets

MARGIN = 0.1  # share of the view's larger side added on each side


def vertices_in_view(points_mm: np.ndarray, world_from_camera: np.ndarray, view: IdealView, width_px: int,
                     height_px: int, margin: float = MARGIN) -> np.ndarray:
    """(N,) bool: the point is in front of the camera and projects inside the view grown by margin times its
    larger side."""
    r, t = world_from_camera[:3, :3], world_from_camera[:3, 3]
    cam = (points_mm - t) @ r  # R^T (x - t), row-wise
    z = cam[:, 2]
    k = view.k_render
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (k[0, 0] * cam[:, 0] + k[0, 1] * cam[:, 1]) / z + k[0, 2]
        v = k[1, 1] * cam[:, 1] / z + k[1, 2]
    m = margin * max(width_px, height_px)
    return (z > 0) & (u > -m) & (u < width_px - 1 + m) & (v > -m) & (v < height_px - 1 + m)


def faces_in_view(world: World, views: tuple[IdealView, IdealView], margin: float = MARGIN) -> np.ndarray:
    """(n_faces,) bool over world.tissue.faces: the face has a vertex in either view (grown by margin) at
    some frame or motion-blur sub-frame of the video. Each frame moves and projects only the vertices no frame
    before it has shown (the same positions as World.state's)."""
    seen = np.zeros(len(world.tissue.vertices_mm), bool)
    w, h = world.rig.width_px, world.rig.height_px
    still = world.tissue_at(0.0).astype(np.float32).astype(np.float64) if world.deform.rigid else None
    for f in range(world.n_frames):
        for offset in dict.fromkeys((0.0, *subframe_offsets(world.spec.optics))):  # sharp frames and sub-frames
            rest = np.flatnonzero(~seen)
            if not len(rest):
                break
            if still is None:
                t = world.time_s(f, offset)
                x = world.tissue_at(t, world.contacts(t), rest).astype(np.float32).astype(np.float64)
            else:  # the tissue does not move (nor does a tool dent it)
                x = still[rest]
            now = np.zeros(len(x), bool)
            for pose, view in zip(world.eyes(f, offset), views):
                now |= vertices_in_view(x, pose, view, w, h, margin)
            seen[rest[now]] = True
    return seen[world.tissue.faces].any(axis=1)
