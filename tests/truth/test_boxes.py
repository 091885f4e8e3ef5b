"""Sphere boxes: the projected outline against closed-form geometry."""

import math

import numpy as np
import pytest

from synthsurg.truth.boxes import labelling_box, outline_size_px, projected_ellipse

F, C = 400.0, 200.0
P = np.array([[F, 0, C, 0], [0, F, C, 0], [0, 0, 1, 0]], dtype=float)


def test_on_axis_sphere_projects_to_a_circle_of_radius_f_r_over_sqrt_z2_minus_r2():
    cx, cy, a1, a2, _ = projected_ellipse(P, np.array([0, 0, 50.0]), 2.5)
    rho = F * 2.5 / math.sqrt(50 ** 2 - 2.5 ** 2)  # the cone of tangent rays has half-angle asin(r / Z)
    assert (cx, cy) == pytest.approx((C, C)) and a1 == pytest.approx(rho) and a2 == pytest.approx(rho)


def test_off_axis_outline_extremes_are_tangent_to_the_sphere():
    centre, r = np.array([12.0, -7.0, 60.0]), 2.5
    cx, cy, a1, a2, ang = projected_ellipse(P, centre, r)
    t = np.radians(ang)
    # leftmost/rightmost points of the ellipse: u = cx +/- sqrt((a1 cos t)^2 + (a2 sin t)^2)
    half_w = math.hypot(a1 * math.cos(t), a2 * math.sin(t))
    for u in (cx - half_w, cx + half_w):
        # the plane through the camera centre and the image line u = const: normal (F, 0, C - u)
        n = np.array([F, 0.0, C - u])
        assert abs(n @ centre) / np.linalg.norm(n) == pytest.approx(r, rel=1e-9)
    assert max(a1, a2) > F * r / math.sqrt(centre @ centre - r * r)  # stretched radially off axis


def test_labelling_box_is_even_and_centred_on_the_rounded_point():
    # on axis at 50 mm: rho = 20.03 px -> outline drawn with radius 20 spans 41 px -> half 20, box 40
    assert outline_size_px(projected_ellipse(P, np.array([0, 0, 50.0]), 2.5)) == (41, 41)
    box = labelling_box(P, np.array([0, 0, 50.0]), (200.4, 199.6), 2.5)
    assert box == (200 - 20, 200 - 20, 40, 40)
    assert all(isinstance(x, int) for x in box)
