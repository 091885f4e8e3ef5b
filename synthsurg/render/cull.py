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

Frame by frame only the vertices no earlier frame has shown are moved and projected, and of those only the
ones in a cube (CELL_MM) whose bounding sphere, grown by how far the tissue can move (World.shift_bound_mm),
reaches into a view: the rest cannot be in it, so the answer is that of projecting every vertex.
"""

from __future__ import annotations

import numpy as np

from synthsurg.world.rig import IdealView
from synthsurg.world.timeline import World, subframe_offsets

MARGIN = 0.1  # share of the view's larger side added on each side
CELL_MM = 10.0  # the side of the cubes the cull groups vertices in (vertex_cells)
SLACK_MM = 0.01  # added to the bound of the tissue's motion: far above its float rounding, far below a cell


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


def view_planes(view: IdealView, width_px: int, height_px: int, margin: float = MARGIN) -> np.ndarray:
    """(5, 3) unit normals, in camera coordinates, of the planes through the camera centre that bound the view
    grown by margin (left, right, top, bottom) and of the image plane's parallel through it (in front): a
    point is in the grown view where it is on the positive side of all five (vertices_in_view)."""
    k = view.k_render
    m = margin * max(width_px, height_px)
    n = np.array([[k[0, 0], k[0, 1], k[0, 2] + m], [-k[0, 0], -k[0, 1], width_px - 1 + m - k[0, 2]],
                  [0.0, k[1, 1], k[1, 2] + m], [0.0, -k[1, 1], height_px - 1 + m - k[1, 2]], [0.0, 0.0, 1.0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def vertex_cells(rest_mm: np.ndarray, cell_mm: float = CELL_MM) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vertices grouped by the cube of cell_mm their rest position lies in: each vertex's cell, and each
    cell's bounding sphere (centre and radius) of its vertices."""
    key = np.floor(rest_mm / cell_mm).astype(np.int64)
    key -= key.min(axis=0)
    key = (key[:, 0] * (key[:, 1].max() + 1) + key[:, 1]) * (key[:, 2].max() + 1) + key[:, 2]
    _, cell = np.unique(key, return_inverse=True)
    order = np.argsort(cell, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(cell[order]) > 0])
    lo, hi = np.minimum.reduceat(rest_mm[order], starts), np.maximum.reduceat(rest_mm[order], starts)
    return cell, (lo + hi) / 2, np.linalg.norm(hi - lo, axis=1) / 2


def spheres_near_view(centres_mm: np.ndarray, radii_mm: np.ndarray, world_from_camera: np.ndarray,
                      planes: np.ndarray) -> np.ndarray:
    """(N,) bool: the sphere reaches the positive side of every plane (view_planes), which it does whenever a
    point of it is in the view; a sphere that is False holds no point in view."""
    r, t = world_from_camera[:3, :3], world_from_camera[:3, 3]
    return ((centres_mm - t) @ (r @ planes.T) > -radii_mm[:, None]).all(axis=1)


def faces_in_view(world: World, views: tuple[IdealView, IdealView], margin: float = MARGIN) -> np.ndarray:
    """(n_faces,) bool over world.tissue.faces: the face has a vertex in either view (grown by margin) at
    some frame or motion-blur sub-frame of the video. Each frame moves and projects only the vertices no frame
    before it has shown, and of those only the ones whose cell (vertex_cells) lies near enough to a view for
    the tissue's motion (World.shift_bound_mm) to bring them into it: the same positions as World.state's."""
    seen = np.zeros(len(world.tissue.vertices_mm), bool)
    w, h = world.rig.width_px, world.rig.height_px
    times = [(f, offset, world.time_s(f, offset)) for f in range(world.n_frames)
             for offset in dict.fromkeys((0.0, *subframe_offsets(world.spec.optics)))]  # frames and sub-frames
    still = world.tissue_at(0.0).astype(np.float32).astype(np.float64) if world.deform.rigid else None
    dent_mm = 0.0 if still is not None else max(
        sum(depth for _, _, depth in world.contacts(t)) for _, _, t in times)
    cell, centres, radii = vertex_cells(world.tissue.vertices_mm)
    radii = radii + world.shift_bound_mm(dent_mm) + SLACK_MM
    planes = [view_planes(view, w, h, margin) for view in views]
    for f, offset, t in times:
        eyes = world.eyes(f, offset)
        near = np.zeros(len(centres), bool)
        for pose, p in zip(eyes, planes):
            near |= spheres_near_view(centres, radii, pose, p)
        rest = np.flatnonzero(~seen & near[cell])
        if not len(rest):
            continue
        if still is None:
            x = world.tissue_at(t, world.contacts(t), rest).astype(np.float32).astype(np.float64)
        else:  # the tissue does not move (nor does a tool dent it)
            x = still[rest]
        now = np.zeros(len(x), bool)
        for pose, view in zip(eyes, views):
            now |= vertices_in_view(x, pose, view, w, h, margin)
        seen[rest[now]] = True
    return seen[world.tissue.faces].any(axis=1)
