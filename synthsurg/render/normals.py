"""Vertex normals of a triangle mesh, each vertex's faces summed in one fixed order.

Mitsuba's own Mesh.recompute_vertex_normals (run whenever vertex positions change) adds each face's
share into its vertices with atomic adds across drjit's threads, so their order, and with it the last
bits of a normal, follows thread timing: the image then changes with machine load. VertexNormals computes
the same normals (Thuermer and Wuethrich's angle weights, as Mitsuba does) in drjit, where one lane sums one
vertex's corners in the order fixed once from the faces, and the renderer uploads them with the positions.
"""

from __future__ import annotations

import numpy as np


class VertexNormals:
    """`normals(positions)`: a mesh's unit vertex normals, flat (x, y, z per vertex) as Mitsuba stores them,
    from its flat float32 positions: per vertex the sum of its faces' unit normals, each weighted by the face's
    angle at the vertex; (1, 0, 0) where no face with an area touches it (Mitsuba's stand-in value)."""

    def __init__(self, mi, faces: np.ndarray, n_vertices: int):
        faces = np.asarray(faces, np.int64).reshape(-1, 3)
        n = len(faces)
        # corner c = i * n + face (corner i of the face); one more corner, of no face and weight 0, pads the slots
        pad = np.zeros((1, 3), np.int64)
        at = np.concatenate([np.roll(faces, -i, axis=1) for i in range(3)] + [pad])  # the corner's vertex first
        whole = np.concatenate([faces] * 3 + [pad])  # the corner's face, in its own order (its normal's sign)
        corner_vertex = at[:-1, 0]
        order = np.argsort(corner_vertex, kind="stable")  # each vertex's corners in corner order
        counts = np.bincount(corner_vertex, minlength=n_vertices)
        rank = np.arange(3 * n) - (np.cumsum(counts) - counts)[corner_vertex[order]]
        slots = np.full((max(int(counts.max(initial=0)), 1), n_vertices), 3 * n, np.int64)
        slots[rank, corner_vertex[order]] = order
        self._mi = mi
        self._at = [mi.UInt32(at[:, j].astype(np.uint32)) for j in range(3)]
        self._face = [mi.UInt32(whole[:, j].astype(np.uint32)) for j in range(3)]
        self._slots = [mi.UInt32(s.astype(np.uint32)) for s in slots]

    def __call__(self, positions):
        import drjit as dr

        mi = self._mi
        p = [dr.gather(mi.Point3f, positions, i) for i in self._face]
        n = mi.Vector3f(dr.cross(p[1] - p[0], p[2] - p[0]))
        area2 = dr.squared_norm(n)
        a, b, c = (dr.gather(mi.Point3f, positions, i) for i in self._at)
        angle = dr.safe_acos(dr.dot(dr.normalize(b - a), dr.normalize(c - a)))
        weighted = dr.select(area2 > 0, n / dr.sqrt(area2) * angle, 0.0)
        dr.eval(weighted)  # once, before every vertex gathers its corners
        total = dr.zeros(mi.Vector3f, dr.width(self._slots[0]))
        for slot in self._slots:  # the same order in every run, whatever the threads
            total += dr.gather(mi.Vector3f, weighted, slot)
        length2 = dr.squared_norm(total)
        return dr.ravel(dr.select(length2 > 0, total / dr.sqrt(length2), mi.Vector3f(1, 0, 0)))
