"""Vertex normals summed in one fixed order in drjit: the values of hand-made meshes, Mitsuba's own on a bumpy
grid, the same bytes on any thread count, and one pair of kernels for meshes of any size."""

import numpy as np
import pytest

from synthsurg.render.mitsuba_env import import_mitsuba
from synthsurg.render.normals import ALIGN_BYTES, VertexNormals, aligned


@pytest.fixture(scope="module")
def mi():
    return import_mitsuba("llvm_ad_rgb")


def normals(mi, v, faces) -> np.ndarray:
    v = np.asarray(v, np.float32)
    return np.array(VertexNormals(mi, faces, len(v))(mi.Float(v.ravel()))).reshape(-1, 3)


def bumpy_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.stack([x, y, 0.1 * np.sin(7 * x) * np.cos(5 * y)], -1).reshape(-1, 3).astype(np.float32)
    i = np.arange(n * n).reshape(n, n)
    faces = np.concatenate([np.stack([i[:-1, :-1], i[1:, :-1], i[:-1, 1:]], -1).reshape(-1, 3),
                            np.stack([i[1:, :-1], i[1:, 1:], i[:-1, 1:]], -1).reshape(-1, 3)])
    return v, faces


def test_a_flat_square_points_up(mi):
    """Two counter-clockwise triangles in z = 0: every normal is +z."""
    v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert np.array_equal(normals(mi, v, np.array([[0, 1, 2], [0, 2, 3]])), np.tile(np.float32([0, 0, 1]), (4, 1)))


def test_faces_are_weighted_by_their_angle_at_the_vertex(mi):
    """At the origin: a face in the xy-plane with a right angle there (normal +z) and one in the xz-plane with
    45 degrees there (normal -y), so the sum is pi/2 z + pi/4 (-y) and the unit normal (0, -1, 2) / sqrt 5. A
    vertex no face uses, and one only a face without area uses, get Mitsuba's stand-in (1, 0, 0)."""
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1], [5, 5, 5], [7, 7, 7]]
    n = normals(mi, v, np.array([[0, 1, 2], [0, 1, 3], [5, 5, 5]]))
    assert np.allclose(n[0], np.array([0, -1, 2]) / np.sqrt(5), atol=1e-6)
    assert np.array_equal(n[4], [1, 0, 0]) and np.array_equal(n[5], [1, 0, 0])


def test_the_normals_mitsuba_computes_on_one_thread(mi):
    """A bumpy 60 x 60 grid: Mitsuba's recompute_vertex_normals (on one thread, where its sums have one order)
    agrees to float32 rounding."""
    import drjit as dr

    v, faces = bumpy_grid(60)
    mesh = mi.Mesh("grid", len(v), len(faces), has_vertex_normals=True)
    p = mi.traverse(mesh)
    p["vertex_positions"] = mi.Float(v.ravel())
    p["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
    threads = dr.thread_count()
    dr.set_thread_count(1)
    try:
        p.update()  # recomputes the normals
        theirs = np.array(mi.traverse(mesh)["vertex_normals"]).reshape(-1, 3)
    finally:
        dr.set_thread_count(threads)
    assert np.abs(normals(mi, v, faces) - theirs).max() < 2e-6


def test_the_same_bytes_on_one_thread_and_on_eight(mi):
    import drjit as dr

    v, faces = bumpy_grid(120)
    threads = dr.thread_count()
    seen = set()
    try:
        for n in (1, 8, 1, 8):
            dr.set_thread_count(n)
            seen.add(normals(mi, v, faces).tobytes())
    finally:
        dr.set_thread_count(threads)
    assert len(seen) == 1


def test_meshes_of_other_sizes_reuse_the_kernels(mi):
    """A grid, then grids of other sizes and a fan whose centre has 12 corners: no kernel is compiled again."""
    import drjit as dr

    def compiled(v, faces) -> list[bool]:
        dr.kernel_history()
        normals(mi, v, faces)
        return [k["cache_hit"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]

    angles = np.linspace(0, 2 * np.pi, 13)[:-1]
    fan_v = np.vstack([[0, 0, 0.2], np.column_stack([np.cos(angles), np.sin(angles), np.zeros(12)])])
    fan_faces = np.column_stack([np.zeros(12, int), 1 + np.arange(12), 1 + (np.arange(12) + 1) % 12])
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        compiled(*bumpy_grid(30))
        again = [compiled(*bumpy_grid(n)) for n in (31, 57, 200)] + [compiled(fan_v, fan_faces)]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert again == [[True, True]] * 4


def test_aligned_copies_start_on_the_boundary():
    x = np.arange(1, 1000, dtype=np.uint32)[1:]  # a view one element into its buffer
    for _ in range(20):
        y = aligned(x)
        assert y.ctypes.data % ALIGN_BYTES == 0 and np.array_equal(y, x)
