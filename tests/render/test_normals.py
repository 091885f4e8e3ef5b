"""Vertex normals summed in face order: the values of hand-made meshes, Mitsuba's own on a bumpy grid."""

import numpy as np

from synthsurg.render.mitsuba_env import import_mitsuba
from synthsurg.render.normals import vertex_normals


def test_a_flat_square_points_up():
    """Two counter-clockwise triangles in z = 0: every normal is +z."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    n = vertex_normals(v, np.array([[0, 1, 2], [0, 2, 3]]))
    assert np.array_equal(n, np.tile(np.float32([0, 0, 1]), (4, 1)))


def test_faces_are_weighted_by_their_angle_at_the_vertex():
    """At the origin: a face in the xy-plane with a right angle there (normal +z) and one in the xz-plane with
    45 degrees there (normal -y), so the sum is pi/2 z + pi/4 (-y) and the unit normal (0, -1, 2) / sqrt 5. A
    vertex no face uses, and one only a face without area uses, get Mitsuba's stand-in (1, 0, 0)."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1], [5, 5, 5], [7, 7, 7]], float)
    faces = np.array([[0, 1, 2], [0, 1, 3], [5, 5, 5]])
    n = vertex_normals(v, faces)
    assert np.allclose(n[0], np.array([0, -1, 2]) / np.sqrt(5), atol=1e-6)
    assert np.array_equal(n[4], [1, 0, 0]) and np.array_equal(n[5], [1, 0, 0])


def test_the_normals_mitsuba_computes_on_one_thread():
    """A bumpy 60 x 60 grid: Mitsuba's recompute_vertex_normals (on one thread, where its sums have one order)
    agrees to float32 rounding."""
    mi = import_mitsuba("llvm_ad_rgb")
    import drjit as dr

    n = 60
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.stack([x, y, 0.1 * np.sin(7 * x) * np.cos(5 * y)], -1).reshape(-1, 3)
    i = np.arange(n * n).reshape(n, n)
    faces = np.concatenate([np.stack([i[:-1, :-1], i[1:, :-1], i[:-1, 1:]], -1).reshape(-1, 3),
                            np.stack([i[1:, :-1], i[1:, 1:], i[:-1, 1:]], -1).reshape(-1, 3)])
    mesh = mi.Mesh("grid", len(v), len(faces), has_vertex_normals=True)
    p = mi.traverse(mesh)
    p["vertex_positions"] = mi.Float(v.astype(np.float32).ravel())
    p["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
    threads = dr.thread_count()
    dr.set_thread_count(1)
    try:
        p.update()  # recomputes the normals
        theirs = np.array(mi.traverse(mesh)["vertex_normals"]).reshape(-1, 3)
    finally:
        dr.set_thread_count(threads)
    assert np.abs(vertex_normals(v, faces) - theirs).max() < 2e-6
