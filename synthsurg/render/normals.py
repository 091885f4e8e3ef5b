"""Vertex normals of a triangle mesh, summed in a fixed order.

Mitsuba's own Mesh.recompute_vertex_normals (run whenever vertex positions change) adds each face's
share into its vertices with atomic adds across drjit's threads, so their order, and with it the last
bits of a normal, follows thread timing: the image then changes with machine load. This computes the
same normals (Thuermer and Wuethrich's angle weights, as Mitsuba does) in numpy, whose sums run in face
order, and the renderer uploads them with the positions.
"""

from __future__ import annotations

import numpy as np


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.sqrt(np.einsum("ij,ij->i", x, x))[:, None]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float32 unit normals: per vertex the sum of its faces' unit normals, each weighted by the face's
    angle at the vertex; (1, 0, 0) where no face with an area touches it (Mitsuba's stand-in value)."""
    v = np.asarray(vertices, np.float32)
    faces = np.asarray(faces, np.int64)
    p0, p1, p2 = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    e01, e02, e12 = p1 - p0, p2 - p0, p2 - p1
    n = np.empty_like(e01)  # e01 x e02, component by component (np.cross is several times slower)
    n[:, 0] = e01[:, 1] * e02[:, 2] - e01[:, 2] * e02[:, 1]
    n[:, 1] = e01[:, 2] * e02[:, 0] - e01[:, 0] * e02[:, 2]
    n[:, 2] = e01[:, 0] * e02[:, 1] - e01[:, 1] * e02[:, 0]
    area2 = np.einsum("ij,ij->i", n, n)
    valid = area2 > 0
    n, faces = n[valid] / np.sqrt(area2[valid])[:, None], faces[valid]
    u01, u02, u12 = _unit(e01[valid]), _unit(e02[valid]), _unit(e12[valid])
    # each corner's angle between its two edges, leaving it
    cosines = (np.einsum("ij,ij->i", u01, u02), -np.einsum("ij,ij->i", u01, u12), np.einsum("ij,ij->i", u02, u12))
    angle = np.arccos(np.clip(np.concatenate(cosines), -1.0, 1.0))
    weighted = np.tile(n, (3, 1)) * angle[:, None]
    corner = faces.T.ravel()  # corner 0 of every face, then corner 1, then 2: bincount adds in this order
    total = np.stack([np.bincount(corner, weighted[:, axis], minlength=len(v)) for axis in range(3)], axis=1)
    length = np.sqrt(np.einsum("ij,ij->i", total, total))[:, None]
    out = np.divide(total, length, out=np.tile([1.0, 0.0, 0.0], (len(v), 1)), where=length > 0)
    return out.astype(np.float32)
