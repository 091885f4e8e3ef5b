"""Leaving out the tissue no view shows changes nothing a camera sees."""

import numpy as np
import pytest

from synthsurg.format.rectify import stereo_rectify
from synthsurg.render.cull import faces_in_view, spheres_near_view, vertex_cells, vertices_in_view, view_planes
from synthsurg.render.renderer import MitsubaRenderer
from synthsurg.truth.keypoints import MaterialPoint, to_rectified
from synthsurg.truth.labels import label_frame
from synthsurg.world.rig import IdealView, ideal_view
from synthsurg.world.timeline import build_world
from tests.conftest import tiny_spec


def test_a_vertex_counts_inside_the_view_grown_by_the_margin():
    """Camera at the origin looking down +z, f 100 px, centre (50, 40), a 100 x 80 image, grown by a tenth of
    its larger side (10 px) on every side: x / z = 0.55 lands at u = 105, inside 99 + 10; 0.7 at u = 120, outside;
    y / z = -0.49 at v = -9, inside -10; -0.51 at v = -11, outside; behind the camera never counts."""
    view = IdealView(np.array([[100.0, 0, 50], [0, 100, 40], [0, 0, 1]]), None, None)
    points = np.array([[0, 0, 10], [5.5, 0, 10], [7, 0, 10], [0, -4.9, 10], [0, -5.1, 10], [0, 0, -10]], float)
    assert vertices_in_view(points, np.eye(4), view, 100, 80).tolist() == [True, True, False, True, False, False]
    assert vertices_in_view(points, np.eye(4), view, 100, 80, margin=0.0).tolist() == \
        [True, False, False, False, False, False]


def test_a_sphere_is_near_the_view_when_it_reaches_inside_the_grown_view():
    """The view above (f 100 px, right edge grown to u = 109, where x / z = 0.59): the plane there has the
    normal (-100, 0, 59) / 116.1, so (7, 0, 10), at u = 120, lies (-700 + 590) / 116.1 = 0.947 mm outside it: a
    sphere of 0.9 mm round it does not reach in, one of 1 mm does. Behind the camera, a sphere reaches in only
    past the camera's plane; spheres straddling the view are near it."""
    view = IdealView(np.array([[100.0, 0, 50], [0, 100, 40], [0, 0, 1]]), None, None)
    planes = view_planes(view, 100, 80)
    centres = np.array([[7, 0, 10], [7, 0, 10], [0, 0, -2], [0, 0, -2], [0, 0, 10], [40, 0, 10]], float)
    radii = np.array([0.9, 1.0, 1.9, 2.1, 0.0, 40.0])
    assert spheres_near_view(centres, radii, np.eye(4), planes).tolist() == [False, True, False, True, True, True]
    moved = np.eye(4)
    moved[:3, 3] = [0, 0, -20]  # the camera 20 mm back: the first sphere is then (-700 + 59 * 30) / 116.1 mm in
    assert spheres_near_view(centres[:1], radii[:1], moved, planes).tolist() == [True]


def test_vertices_are_grouped_in_cubes_with_their_bounding_spheres():
    """With 10 mm cubes, (0, 0, 0), (1, 2, 2) and (9, 0, 0) share one, round (4.5, 1, 1) of radius
    |(9, 2, 2)| / 2; (15, 0, 0) has its own, of radius 0."""
    rest = np.array([[0, 0, 0], [15, 0, 0], [1, 2, 2], [9, 0, 0]], float)
    cell, centres, radii = vertex_cells(rest, 10.0)
    assert cell[0] == cell[2] == cell[3] != cell[1]
    assert centres[cell[0]] == pytest.approx([4.5, 1, 1]) and radii[cell[0]] == pytest.approx(np.sqrt(89) / 2)
    assert centres[cell[1]] == pytest.approx([15, 0, 0]) and radii[cell[1]] == 0


@pytest.fixture(scope="module")
def wide_world():
    """A patch much wider than the view (300 mm under a 160 px view), organs and a tool on it."""
    spec = tiny_spec(tissue={"grid": 96, "texture_px": 256, "size_mm": 300.0}, tools={"passes_per_min": [6.0, 6.0]},
                     organs={"solid": 1, "bowel": 2, "fat": 1, "fascia": 1, "spread_mm": 40.0})
    world = build_world(spec, 3, 0)
    return world, views_of(world)


def views_of(world) -> tuple:
    rig = world.rig
    return tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in
                 ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))


def every_vertex_projected(world, views) -> np.ndarray:
    """faces_in_view's answer the long way: every vertex of every frame's whole state projected."""
    seen = np.zeros(len(world.tissue.vertices_mm), bool)
    w, h = world.rig.width_px, world.rig.height_px
    for f in range(world.n_frames):
        state = world.state(f, blood=False)
        for pose, view in ((state.world_from_left, views[0]), (state.world_from_right, views[1])):
            seen |= vertices_in_view(state.tissue_mm, pose, view, w, h)
    return seen[world.tissue.faces].any(axis=1)


def test_the_cull_keeps_the_faces_every_frames_whole_tissue_shows(wide_world):
    """Moving and projecting only the vertices not yet seen, and near enough to a view for the motion to bring
    them in, keeps the same faces as projecting all of them in every frame: for tissue that breathes under a
    tool, for still tissue (rigid, whose frames share one), and for tissue sliding far."""
    world, views = wide_world
    assert any(world.contacts(world.time_s(f)) for f in range(world.n_frames))  # a tip dents it somewhere
    assert np.array_equal(faces_in_view(world, views), every_vertex_projected(world, views))
    for motion in ({"rigid": True}, {"breathing_slide_mm": [12.0, 12.0], "breathing_mm": [4.0, 4.0],
                                     "heartbeat_mm": [0.8, 0.8], "heartbeat_lateral_mm": [3.0, 3.0]}):
        # still tissue; and tissue whose slide brings in view what at rest is a cell or more outside it
        other = build_world(tiny_spec(tissue={"grid": 96, "texture_px": 256, "size_mm": 300.0}, motion=motion), 3, 1)
        other_views = views_of(other)
        shown = faces_in_view(other, other_views)
        assert 0.02 < shown.mean() < 0.8 and np.array_equal(shown, every_vertex_projected(other, other_views))


def test_culled_and_whole_scenes_show_the_same(wide_world):
    """Every pixel's ray of both views, in several frames: the same surface, triangle (of the whole
    tissue mesh) and distance with the never-seen faces left out as with every face built."""
    world, views = wide_world
    shown = faces_in_view(world, views)
    assert 0.02 < shown.mean() < 0.8  # the test leaves something out, and keeps something
    culled = MitsubaRenderer(world, views, 1, "llvm_ad_rgb")
    whole = MitsubaRenderer(world, views, 1, "llvm_ad_rgb", cull=False)
    w, h = world.rig.width_px, world.rig.height_px
    px = np.stack(np.meshgrid(np.arange(w), np.arange(h)), -1).reshape(-1, 2).astype(float)
    tools_seen = 0
    for f in (0, 11, 23):
        state = world.state(f)
        culled.update(state)
        whole.update(state)
        for view in (0, 1):
            o, d = whole.camera_rays(view, px)
            a, b = culled.surface_hits(o, d), whole.surface_hits(o, d)
            assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2]) and np.array_equal(a[0], b[0])
            assert (b[1] == 0).mean() > 0.5  # mostly tissue, and the faces hit are all kept
            assert shown[b[2][b[1] == 0]].all()
            tools_seen += (b[1] > 0).sum()
        for a, b in zip(culled.render(5), whole.render(5)):
            assert np.array_equal(a, b)  # the same images
    assert tools_seen > 0  # a tool's triangles map back as before


def test_labels_at_the_image_edge_are_those_of_the_whole_scene(wide_world):
    """Points on the tissue within 4 px of the image's edge, and just outside it (their sphere patches'
    rays reach past the edge): the same labels, reasons and hidden fractions with the culled scene."""
    world, views = wide_world
    rig = world.rig
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    culled = MitsubaRenderer(world, views, 1, "llvm_ad_rgb")
    whole = MitsubaRenderer(world, views, 1, "llvm_ad_rgb", cull=False)
    rng = np.random.default_rng(0)
    state = world.state(17)
    culled.update(state)
    whole.update(state)
    centroid = state.tissue_mm[world.tissue.faces].mean(axis=1)
    _, uv, _, front = to_rectified(centroid, state.world_from_left, rect)
    w, h = rig.width_px, rig.height_px
    gap = np.minimum.reduce([uv[:, 0], w - 1 - uv[:, 0], uv[:, 1], h - 1 - uv[:, 1]])
    edge = np.flatnonzero(front & (gap > -6) & (gap < 4))
    faces = rng.choice(edge, size=min(150, len(edge)), replace=False)
    points = [MaterialPoint(int(f), (1 / 3, 1 / 3, 1 / 3)) for f in faces]
    a = label_frame(state, points, world.tissue.faces, rect, w, h, world.spec.truth, culled.first_hits, None)
    b = label_frame(state, points, world.tissue.faces, rect, w, h, world.spec.truth, whole.first_hits, None)
    assert sum(k.visible for k in b) >= 20 and sum(not k.visible for k in b) >= 20
    assert a == b
