"""Texture charts: answers on paper for a tube, a cone and a flat footprint; the atlas stacks charts row on
row; its texels find their rest points."""

import numpy as np
import pytest

from synthsurg.world.charts import dome_chart_mm, rest_points, stack, tube_chart_mm

R, H = 20.0, 15.0  # a cone of radius 20 mm and height 15 mm: its slant is 25 mm over 20


def test_a_tubes_chart_runs_along_its_centre_line_and_round_it_from_the_bottom():
    k = 8
    angle = 2 * np.pi * np.arange(k) / k
    radius = np.array([2.0, 4.0, 4.0])  # a tapered first ring
    x = np.array([0.0, 3.0, 7.0])  # rings along x, 3 and 4 mm apart; sector 0 points along +y (the side Bowel.mesh starts at), then over the top
    rings = np.stack([np.column_stack([np.full(k, xi), r * np.cos(angle), r * np.sin(angle)])
                      for xi, r in zip(x, radius)])
    got = tube_chart_mm(rings, 4.0).reshape(3, k, 2)
    assert got[..., 0] == pytest.approx(np.repeat(x[:, None], k, axis=1))
    from_bottom = np.mod(angle + np.pi / 2, 2 * np.pi)  # sector 6 (at 3/2 pi) is the bottom: around 0
    assert got[..., 1] == pytest.approx(np.broadcast_to(4.0 * from_bottom, (3, k)))  # at the nominal radius


def cone_chart(xy):
    return dome_chart_mm(xy, (3.0, -2.0), lambda a: np.full(np.shape(a), R),
                         lambda x, y: H * (1 - np.hypot(x - 3.0, y + 2.0) / R))


def test_a_cones_chart_is_its_planar_map_stretched_by_its_slant():
    rng = np.random.default_rng(0)
    r, a = R * np.sqrt(rng.random(200)) * 0.999, rng.uniform(-np.pi, np.pi, 200)
    xy = np.column_stack([3.0 + r * np.cos(a), -2.0 + r * np.sin(a)])
    assert cone_chart(xy) == pytest.approx((xy - [3.0, -2.0]) * 25.0 / 20.0, abs=1e-9)


def test_a_flat_footprints_chart_is_the_planar_map():
    xy = np.array([[1.0, 2.0], [-5.0, 0.5], [0.0, -4.0]])
    got = dome_chart_mm(xy, (0.0, 0.0), lambda a: 10.0 / np.hypot(np.cos(a), np.sin(a) / 0.5),  # an ellipse
                        lambda x, y: np.zeros(np.shape(x)))
    assert got == pytest.approx(xy, abs=1e-9)


def test_charts_stack_in_the_atlas_each_from_zero_along_it():
    a = np.array([[5.0, 0.0], [65.0, 30.0]])  # boxes from (5, 0) to (65, 30) and from (-25, -25) to (25, 25)
    b = np.array([[-25.0, -25.0], [25.0, 25.0]])
    assert np.allclose(stack([a, b, a]), [[-5.0, 0.0], [25.0, 56.0], [-5.0, 82.0]])  # 1 mm apart


@pytest.mark.parametrize("chunk", [1 << 16, 5])  # all covered texels at once, or 5 at a time
def test_each_texel_finds_its_rest_point_and_a_seam_is_left_out(monkeypatch, chunk):
    monkeypatch.setattr("synthsurg.world.charts.REST_CHUNK", chunk)
    # a 4 x 3 mm rectangle of the atlas (two triangles) onto a rest rectangle turned a quarter and halved
    atlas = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])
    rest = np.column_stack([10 - 0.5 * atlas[:, 1], 20 + 0.5 * atlas[:, 0], np.zeros(4)])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    got = rest_points(atlas, rest, faces, 0.5, (8, 10))  # texels of 0.5 mm: 8 covered across, 6 down
    i, j = np.mgrid[:8, :10]
    cx, cy = (j + 0.5) * 0.5, (i + 0.5) * 0.5
    inside = (cx < 4) & (cy < 3)
    assert got[inside] == pytest.approx(np.column_stack([10 - 0.5 * cy[inside], 20 + 0.5 * cx[inside]]))
    assert np.isnan(got[(cx > 4.5) | (cy > 3.5)]).all()  # a texel clear of the rectangle: no rest point
    # a face without area in the atlas is left out, as is one with its second vertex far off there (an edge 20
    # times longer than at rest: a seam)
    assert np.isnan(rest_points(np.zeros((4, 2)), rest, faces, 0.5, (8, 10))).all()
    seam = atlas.copy()
    seam[1, 0] = 80.0
    assert np.isnan(rest_points(seam, rest, faces[:1], 0.5, (8, 10))).all()


def test_a_domes_chart_runs_on_flat_past_its_rim():
    xy = np.array([[3.0 + 30.0, -2.0]])  # 10 mm past the cone's rim, on the flat: its slant (25) and 10 more
    assert np.allclose(cone_chart(xy), [[35.0, 0.0]], atol=1e-6)
