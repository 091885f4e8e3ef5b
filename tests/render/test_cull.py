"""Leaving out the tissue no view shows changes nothing a camera sees."""

import numpy as np
import pytest

from synthsurg.render.cull import faces_in_view, vertices_in_view
from synthsurg.render.renderer import MitsubaRenderer
from synthsurg.world.rig import IdealView, ideal_view
from synthsurg.world.timeline import build_world
from tests.conftest import tiny_spec


def test_a_vertex_counts_inside_the_view_grown_by_the_margin():
    """Camera at the origin looking down +z, f 100 px, centre (50, 40), a 100 x 80 image: x / z = 0.55 lands
    at u = 105, inside 99 + 0.1 * 100; x / z = 0.7 at u = 120, outside; behind the camera never counts."""
    view = IdealView(np.array([[100.0, 0, 50], [0, 100, 40], [0, 0, 1]]), None, None)
    points = np.array([[0, 0, 10], [5.5, 0, 10], [7, 0, 10], [0, -4.5, 10], [0, -5.5, 10], [0, 0, -10]], float)
    assert vertices_in_view(points, np.eye(4), view, 100, 80).tolist() == [True, True, False, True, False, False]
    assert vertices_in_view(points, np.eye(4), view, 100, 80, margin=0.0).tolist() == \
        [True, False, False, False, False, False]


@pytest.fixture(scope="module")
def wide_world():
    """A patch much wider than the view (300 mm under a 160 px view), organs and a tool on it."""
    spec = tiny_spec(tissue={"grid": 96, "texture_px": 256, "size_mm": 300.0}, tools={"passes_per_min": [6.0, 6.0]},
                     organs={"solid": 1, "bowel": 2, "fat": 1, "fascia": 1, "spread_mm": 40.0})
    world = build_world(spec, 3, 0)
    rig = world.rig
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in
                  ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))
    return world, views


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
            assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
            assert np.allclose(a[0], b[0], rtol=0, atol=1e-4, equal_nan=False)
            assert (b[1] == 0).mean() > 0.5  # mostly tissue, and the faces hit are all kept
            assert shown[b[2][b[1] == 0]].all()
            tools_seen += (b[1] > 0).sum()
        assert np.abs(culled.render(5)[0] - whole.render(5)[0]).max() < 1e-6  # the same image (to float rounding)
    assert tools_seen > 0  # a tool's triangles map back as before
