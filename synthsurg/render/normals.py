"""Vertex normals of a triangle mesh, each vertex's corners summed in one fixed order, in drjit.

Mitsuba's own Mesh.recompute_vertex_normals (run whenever vertex positions change) adds each face's
share into its vertices with atomic adds across drjit's threads, so their order, and with it the last
bits of a normal, follows thread timing: the image then changes with machine load. VertexNormals computes
the same normals (Thuermer and Wuethrich's angle weights, as Mitsuba does) on all cores: one kernel weighs
every corner, then one lane per vertex sums its corners in the order fixed once from the faces (a loop of
as many steps as the vertex has corners), and the renderer uploads them with the positions.

Two kernels whatever the mesh: its sizes are no literals, and its index arrays are 64-byte aligned, since
drjit marks a buffer's loads with its alignment and a different mark is a different kernel to compile.
"""

from __future__ import annotations

import numpy as np

ALIGN_BYTES = 64


def aligned(x: np.ndarray) -> np.ndarray:
    """A copy of x whose buffer starts on a 64-byte boundary (numpy's own start where its allocator puts them)."""
    x = np.ascontiguousarray(x)
    buf = np.empty(x.nbytes + ALIGN_BYTES, np.uint8)
    start = -buf.ctypes.data % ALIGN_BYTES
    out = buf[start:start + x.nbytes].view(x.dtype).reshape(x.shape)
    out[...] = x
    return out


class VertexNormals:
    """`normals(positions)`: a mesh's unit vertex normals, flat (x, y, z per vertex) as Mitsuba stores them,
    from its flat float32 positions (a drjit Float): per vertex the sum of its faces' unit normals, each
    weighted by the face's angle at the vertex; (1, 0, 0) where no face with an area touches it (Mitsuba's
    stand-in value)."""

    def __init__(self, mi, faces: np.ndarray, n_vertices: int):
        faces = np.asarray(faces, np.int64).reshape(-1, 3)
        # corner i * n_faces + f is corner i of face f: its vertex first, then the face's next two
        corners = np.concatenate([np.roll(faces, -i, axis=1) for i in range(3)])
        order = np.argsort(corners[:, 0], kind="stable")  # each vertex's corners, in corner order
        counts = np.bincount(corners[:, 0], minlength=n_vertices)

        def uint32(x: np.ndarray):
            return mi.UInt32(aligned(np.asarray(x, np.uint32)))

        self._mi = mi
        self._corner = [uint32(corners[:, j]) for j in range(3)]
        self._face = [uint32(np.tile(faces[:, j], 3)) for j in range(3)]  # the corner's face in its own order
        self._order = uint32(order)
        self._first = uint32(np.cumsum(counts) - counts)
        self._count = uint32(counts)

    def __call__(self, positions):
        import drjit as dr

        mi = self._mi
        p0, p1, p2 = (dr.gather(mi.Point3f, positions, i) for i in self._face)
        n = dr.cross(p1 - p0, p2 - p0)
        area2 = dr.squared_norm(n)
        a, b, c = (dr.gather(mi.Point3f, positions, i) for i in self._corner)
        angle = dr.safe_acos(dr.dot(dr.normalize(b - a), dr.normalize(c - a)))
        weighted = dr.ravel(dr.select(area2 > 0, n / dr.sqrt(area2) * angle, 0.0))
        dr.eval(weighted)  # once, before every vertex gathers its corners
        first, count, order = self._first, self._count, self._order

        def more(i, total):
            return i < count

        def add(i, total):
            return i + 1, total + dr.gather(mi.Vector3f, weighted, dr.gather(mi.UInt32, order, first + i))

        _, total = dr.while_loop((dr.zeros(mi.UInt32, dr.width(count)), dr.zeros(mi.Vector3f, dr.width(count))),
                                 more, add)
        length2 = dr.squared_norm(total)
        return dr.ravel(dr.select(length2 > 0, total / dr.sqrt(length2), mi.Vector3f(1, 0, 0)))
