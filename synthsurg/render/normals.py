"""Vertex normals of a triangle mesh, summed in a fixed order.

Mitsuba's own Mesh.recompute_vertex_normals (run whenever vertex positions change) adds each face's
share into its vertices with atomic adds across drjit's threads, so their order, and with it the last
bits of a normal, follows thread timing: the image then changes with machine load. This computes the
same normals (Thuermer and Wuethrich's angle weights, as Mitsuba does) in numpy, whose sums run in face
order, and the renderer uploads them with the positions.
"""

from __future__ import annotations

import numpy as np


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float32 unit normals: per vertex the sum of its faces' unit normals, each weighted by the face's
    angle at the vertex; (1, 0, 0) where no face with an area touches it (Mitsuba's stand-in value)."""
    v = np.asarray(vertices, np.float32)
    faces = np.asarray(faces, np.int64)
    corners = v[faces]  # (F, 3 corners, 3)
    n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    valid = length[:, 0] > 0
    n = n[valid] / length[valid]
    corners, faces = corners[valid], faces[valid]
    total = np.zeros((len(v), 3))
    for i in range(3):
        d0 = corners[:, (i + 1) % 3] - corners[:, i]
        d1 = corners[:, (i + 2) % 3] - corners[:, i]
        d0 /= np.linalg.norm(d0, axis=1, keepdims=True)
        d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
        angle = np.arccos(np.clip(np.einsum("ij,ij->i", d0, d1), -1.0, 1.0))
        weighted = n * angle[:, None]
        for axis in range(3):  # bincount adds in input order
            total[:, axis] += np.bincount(faces[:, i], weighted[:, axis], minlength=len(v))
    length = np.linalg.norm(total, axis=1, keepdims=True)
    out = np.divide(total, length, out=np.tile([1.0, 0.0, 0.0], (len(v), 1)), where=length > 0)
    return out.astype(np.float32)
