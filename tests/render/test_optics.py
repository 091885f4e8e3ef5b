"""Image-formation effects with answers derived by hand."""

import numpy as np
import pytest

from synthsurg.render.optics import (apply_effects, interlace, next_exposure, normal_quantiles, smoke_layer,
                                     standard_normal, vignette_gain)
from synthsurg.world.smoke import smoke_density
from synthsurg.spec import OpticsSpec


def test_vignette_is_one_at_the_centre_and_one_minus_strength_at_corners():
    g = vignette_gain(101, 81, 0.4)[..., 0]
    assert g[40, 50] == pytest.approx(1.0) and g[0, 0] == pytest.approx(0.6) and g[80, 100] == pytest.approx(0.6)


def test_interlace_takes_odd_rows_from_the_previous_frame():
    a, b = np.zeros((4, 3, 3), np.uint8), np.full((4, 3, 3), 9, np.uint8)
    out = interlace(a, b)
    assert (out[0::2] == 0).all() and (out[1::2] == 9).all() and interlace(a, None) is a


def test_auto_exposure_steps_towards_target():
    spec = OpticsSpec(auto_exposure=True, exposure_target=0.4, exposure_speed=1.0)
    img = np.full((8, 8, 3), int(0.2 * 255), np.uint8)
    # brightness 0.2 of target 0.4: sRGB ~ linear^(1/2.2), so exposure x 2^2.2
    assert next_exposure(1.0, img, spec) == pytest.approx((0.4 / (51 / 255)) ** 2.2)
    half = OpticsSpec(auto_exposure=True, exposure_target=0.4, exposure_speed=0.5)
    assert next_exposure(1.0, img, half) == pytest.approx((0.4 / (51 / 255)) ** 1.1)
    assert next_exposure(1.0, img, OpticsSpec()) == 1.0  # off
    # the mean counts in whole levels, so a one-level flip of a pixel changes nothing: 51 and 51 + 1/64
    flipped = img.copy()
    flipped[0, 0, 0] += 1
    assert next_exposure(1.0, flipped, spec) == next_exposure(1.0, img, spec)
    brighter = np.full((8, 8, 3), 52, np.uint8)
    assert next_exposure(1.0, brighter, spec) == pytest.approx((0.4 / (52 / 255)) ** 2.2)


def test_noise_std_at_mid_grey_and_effects_off_is_identity():
    img = np.full((200, 200, 3), 128, np.uint8)
    out = apply_effects(img, OpticsSpec(noise_levels=4.0), np.random.default_rng(0), None, None)
    assert out.astype(float).mean() == pytest.approx(128, abs=0.1) and out.astype(float).std() == pytest.approx(4, rel=0.03)
    assert apply_effects(img, OpticsSpec(), np.random.default_rng(0), None, None) is img


def test_smoke_density_in_range_and_drifts():
    a = smoke_layer(64, 48, 0.0, np.random.default_rng(1))
    b = smoke_layer(64, 48, 2.0, np.random.default_rng(1))
    assert a.min() >= 0 and a.max() <= 1 and not np.allclose(a, b)
    # the truth reads the haze at a keypoint with smoke_density: the layer holds the same values
    at = smoke_density(np.float32(17 / 64), np.float32(30 / 48), 2.0, np.random.default_rng(1))
    assert b[30, 17, 0] == pytest.approx(float(at), abs=1e-6)


def test_the_noise_quantiles_are_a_symmetric_unit_normal():
    q = normal_quantiles()
    assert len(q) == 65536 and np.array_equal(q, -q[::-1]) and np.all(np.diff(q) > 0)
    assert q.astype(np.float64).std() == pytest.approx(1.0, abs=1e-4)
    # the middle of the first step of probability, 0.5 / 65536, lies 4.32 sigma below the mean
    assert q[0] == pytest.approx(-4.3249, abs=1e-3)


def test_normal_draws_follow_the_normal_and_their_seed():
    z = standard_normal(np.random.default_rng(7), (1000, 1000))
    assert z.dtype == np.float32 and z.shape == (1000, 1000)
    assert abs(z.mean()) < 0.005 and z.std() == pytest.approx(1.0, abs=0.005)
    # the share within one sigma is 0.6827 (erf(1/sqrt 2)); its standard error here is 0.0005
    assert np.mean(np.abs(z) < 1) == pytest.approx(0.6827, abs=0.002)
    assert np.array_equal(standard_normal(np.random.default_rng(7), (1000, 1000)), z)
