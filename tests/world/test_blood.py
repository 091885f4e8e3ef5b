"""Blood pools and streams: growth, shape and the sampled map, against answers worked out by hand."""

import numpy as np

from synthsurg.spec import BloodSpec
from synthsurg.world.blood import (EDGE_MM, STREAM_GROW_S, SUCTION_S, Bleed, BloodMap, coverage, downhill_course,
                                  sample_bleeds, stream)


def pool(stretch=1.0, downhill=(1.0, 0.0), start_s=0.0, end_s=100.0, max_radius_mm=5.0):
    # area grows at 4 pi mm^2/s: a round pool's radius is 2 sqrt(t) mm
    return Bleed(0.0, 0.0, start_s, 4 * np.pi * stretch, max_radius_mm, stretch, downhill, end_s)


def test_radius_grows_with_area_then_stops_then_is_suctioned():
    b = pool(end_s=10.0)
    assert b.radius_mm(-0.1) == 0.0
    assert np.isclose(b.radius_mm(1.0), 2.0) and np.isclose(b.radius_mm(4.0), 4.0)
    assert b.radius_mm(9.0) == 5.0  # grown to max_radius_mm
    assert np.isclose(b.radius_mm(10.0 + SUCTION_S / 2), 2.5) and b.radius_mm(10.0 + SUCTION_S) == 0.0
    assert np.isclose(pool(stretch=2.0).radius_mm(1.0), 2.0)  # the rate counts the stretched area


def test_round_pool_coverage_at_its_centre_edge_and_outside():
    x = np.array([0.0, 1.9, 2.0, 2.0 + EDGE_MM / 2, 3.0])
    c = coverage(x, np.zeros_like(x), 1.0, (pool(),))  # radius 2 mm
    assert np.allclose(c, [1.0, 0.75, 0.5, 0.0, 0.0])
    assert np.allclose(coverage(np.zeros(2), np.array([2.0, -2.0]), 1.0, (pool(),)), 0.5)  # round
    # wobble +1 makes the outline 25 % larger: 2.5 mm; -1 smaller: 1.5 mm
    assert np.allclose(coverage(np.array([2.5, 1.5]), np.zeros(2), 1.0, (pool(),), np.array([1.0, -1.0])), 0.5)


def test_a_stretched_pool_runs_downhill():
    b = pool(stretch=2.0, downhill=(0.0, -1.0))  # r = 2: from y = +2 (uphill, behind the source) to y = -6
    y = np.array([2.0, -6.0, 6.0, -2.0, -2.0])
    x = np.array([0.0, 0.0, 0.0, 2.0, 2.1])
    assert np.allclose(coverage(x, y, 1.0, (b,)), [0.5, 0.5, 0.0, 0.5, 0.25])


def test_map_image_is_the_coverage_at_texel_centres():
    rng = np.random.default_rng(0)
    bleeds = (Bleed(3.0, -4.0, 0.0, 30.0, 4.0, 2.0, (0.6, 0.8), 100.0),
              Bleed(-10.0, 9.0, 0.5, 10.0, 3.0, 1.0, (1.0, 0.0), 100.0),
              Bleed(40.0, 40.0, 50.0, 10.0, 3.0, 1.0, (1.0, 0.0), 100.0))  # not started yet
    m = BloodMap(bleeds, 100.0, 200, rng.uniform(-1, 1, (200, 200)))
    c = -50 + (np.arange(200) + 0.5) * 0.5
    x, y = np.meshgrid(c, c)  # row i: y, column j: x
    img = m.image(2.0)
    assert np.array_equal(img, coverage(x, y, 2.0, bleeds, m.wobble))
    assert img[np.searchsorted(c, -4.0), np.searchsorted(c, 3.0)] == 1.0 and img.max() == 1.0
    assert np.array_equal(m.at(x[::7, ::7], y[::7, ::7], 2.0), img[::7, ::7])


def test_sampled_sources_run_down_the_slope_near_the_target():
    spec = BloodSpec(bleeds_per_min=(30.0, 30.0), offset_mm=(2.0, 5.0))
    target = np.array([10.0, 20.0, 0.0])
    bleeds = sample_bleeds(spec, 60.0, target, lambda x, y: 0.1 * x, np.random.default_rng(1))
    assert 15 <= len(bleeds) <= 45  # Poisson, mean 30
    for b in bleeds:
        assert 2.0 - 1e-9 <= np.hypot(b.x_mm - 10.0, b.y_mm - 20.0) <= 5.0 + 1e-9
        assert np.allclose(b.downhill, (-1.0, 0.0))
        assert 0 <= b.start_s <= 60.0 and b.end_s >= b.start_s + np.pi * b.stretch * b.max_radius_mm ** 2 / b.rate_mm2_s
    again = sample_bleeds(spec, 60.0, target, lambda x, y: 0.1 * x, np.random.default_rng(1))
    assert again == bleeds
    assert sample_bleeds(BloodSpec(), 60.0, target, lambda x, y: 0.0, np.random.default_rng(1)) == ()  # off by default


def test_downhill_course_follows_the_steepest_slope_and_stops_where_level():
    plane = downhill_course((0.0, 0.0), 3.0, 0.5, lambda x, y: -0.5 * x)  # falls towards +x
    assert np.allclose(plane, np.column_stack([np.arange(7) * 0.5, np.zeros(7)]))
    bowl = downhill_course((2.0, 0.0), 10.0, 0.5, lambda x, y: x ** 2 + y ** 2)
    assert np.allclose(bowl, [[2, 0], [1.5, 0], [1, 0], [0.5, 0], [0, 0]])  # level at the bottom: it ends there
    # off the grid of steps: 2.1 -> ... -> 0.1; the next step (to -0.4) would climb, so it stops at 0.1
    off = downhill_course((2.1, 0.0), 10.0, 0.5, lambda x, y: x ** 2 + y ** 2)
    assert np.allclose(off, np.column_stack([2.1 - 0.5 * np.arange(5), np.zeros(5)]))
    assert len(downhill_course((0.0, 0.0), 0.3, 0.1, lambda x, y: -x)) == 4  # 0.3 / 0.1 is 2.9999...: 3 steps


def test_a_stream_runs_downhill_at_its_speed_then_is_suctioned():
    # width 1.5 mm: pools of radius 0.75 every 0.5 mm from x = 0 to 3; the front reaches x at 1 + x / 2 s
    drops = tuple(stream((0.0, 0.0), 1.0, 1.5, 3.0, 2.0, 1.0, lambda x, y: -x))
    assert len(drops) == 7 and np.allclose([d.start_s for d in drops], 1 + np.arange(7) * 0.25)
    at = lambda x, y, t: float(coverage(np.array([x]), np.array([y]), t, drops)[0])  # noqa: E731
    assert at(2.5, 0.0, 2.0) == 0.0  # the front is at x = 2 and the pool there has not grown yet
    assert at(2.5, 0.0, 3.0) == 1.0 and np.isclose(at(2.5, 0.75, 3.0), 0.5)  # grown: 0.75 mm either side
    assert at(3.5, 0.0, 3.0) == 1.0 and at(4.0, 0.0, 3.0) == 0.0  # a rounded end, 0.75 mm past the last pool
    end_s = 1 + 3.0 / 2 + STREAM_GROW_S + 1.0  # the front stops at 2.5 s; held 1 s once grown
    assert all(d.end_s == end_s for d in drops) and at(2.5, 0.0, end_s + SUCTION_S) == 0.0


def test_streams_are_drawn_after_the_pools():
    target = np.array([0.0, 0.0, 0.0])
    pools = sample_bleeds(BloodSpec(bleeds_per_min=(6.0, 6.0)), 60.0, target, lambda x, y: -x, np.random.default_rng(4))
    both = sample_bleeds(BloodSpec(bleeds_per_min=(6.0, 6.0), streams_per_min=(3.0, 3.0), stream_width_mm=(1.5, 1.5),
                                   stream_length_mm=(3.0, 3.0)), 60.0, target, lambda x, y: -x, np.random.default_rng(4))
    assert both[:len(pools)] == pools and len(pools) > 0
    drops = both[len(pools):]
    assert len(drops) > 0 and len(drops) % 7 == 0  # whole streams of 7 pools each
    assert all(d.max_radius_mm == 0.75 and d.stretch == 1.0 for d in drops)
