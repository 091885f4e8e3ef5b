"""Image statistics on hand-made images whose values follow on paper."""

import numpy as np
import pytest

from synthsurg.surgt import image_stats as S


def grey(h, w, v):
    return np.full((h, w, 3), v, np.uint8)


def test_uniform_image_has_no_spread_gradient_or_highlights():
    st = S.image_stats(grey(512, 640, 128))
    assert st["luma_mean"] == pytest.approx(128, abs=1e-3)
    assert st["luma_std"] == pytest.approx(0, abs=1e-3)
    assert st["grad_mean"] == pytest.approx(0, abs=1e-4)
    assert st["specular_fraction"] == 0 and st["red_dominant_fraction"] == 0  # R = G = B: not strictly red
    assert st["lab_a_mean"] == pytest.approx(0, abs=0.01) and st["lab_b_mean"] == pytest.approx(0, abs=0.01)
    assert np.isnan(st["spectral_slope"])  # zero power at every frequency: nothing to fit
    assert st["upscaled"] == 0


def test_half_white_half_black_luma_mean_and_std():
    im = grey(100, 200, 0)
    im[:, 100:] = 255
    m, s = S.luma_mean_std(im)
    assert m == pytest.approx(127.5, abs=1e-3) and s == pytest.approx(127.5, abs=1e-3)  # Y = 0.299+0.587+0.114 = 1
    # a coloured pixel: Y = 0.299 * 200 + 0.587 * 100 + 0.114 * 50
    assert S.luminance(np.array([[[200, 100, 50]]], np.uint8))[0, 0] == pytest.approx(59.8 + 58.7 + 5.7, abs=1e-3)


def test_specular_fraction_counts_near_white_pixels_only():
    im = grey(10, 100, 128)
    im[:, :7] = 255  # 7 %: white
    im[:, 7:10] = (255, 200, 200)  # 3 %: S = 55/255 = 0.216 <= 0.25, V 255: a highlight
    im[:, 10:20] = (255, 180, 180)  # S = 75/255 = 0.294: tinted, not a highlight
    im[:, 20:30] = 234  # white but V < 235
    assert S.specular_fraction(im) == pytest.approx(0.10)


def test_pure_red_is_red_dominant_with_known_lab():
    im = np.zeros((8, 8, 3), np.uint8)
    im[..., 0] = 255
    assert S.red_dominant_fraction(im) == 1
    a, b = S.lab_ab_means(im)
    assert a == pytest.approx(80.1, abs=0.1) and b == pytest.approx(67.2, abs=0.1)  # CIELAB of sRGB red
    im[:, 4:] = (0, 255, 0)
    assert S.red_dominant_fraction(im) == 0.5


def test_linear_ramp_gives_eight_times_its_slope():
    """Sobel 3x3 on Y = s x: (1 + 2 + 1) rows times a central difference of 2 s."""
    s = 0.25
    x = np.arange(640, dtype=np.float32) * s
    im = np.repeat(np.repeat(x[None, :, None], 64, axis=0), 3, axis=2).astype(np.uint8)  # steps of 1 every 4 px
    y = np.tile(x, (64, 1))
    assert S.grad_mean(y) == pytest.approx(8 * s, rel=1e-5)
    assert S.grad_mean(S.luminance(im)) == pytest.approx(8 * s, rel=0.02)  # quantised: same mean slope


def noise_image(h, w, alpha, seed=0):
    """Gaussian noise whose power falls as f^-alpha (amplitude f^-alpha/2, random phases)."""
    rng = np.random.default_rng(seed)
    f = np.hypot(np.fft.fftfreq(h)[:, None], np.fft.fftfreq(w)[None, :])
    f[0, 0] = 1
    amp = f ** (-alpha / 2)
    amp[0, 0] = 0
    return np.fft.ifft2(amp * np.exp(2j * np.pi * rng.random((h, w)))).real


@pytest.mark.parametrize("alpha", [1.0, 2.0, 3.0])
def test_power_law_noise_gives_its_spectral_slope(alpha):
    z = noise_image(512, 640, alpha)
    assert S.spectral_slope(z) == pytest.approx(-alpha, abs=0.08)
    u = np.clip(np.rint((z - z.mean()) / z.std() * 40 + 128), 0, 255).astype(np.uint8)
    assert S.image_stats(np.repeat(u[..., None], 3, axis=2))["spectral_slope"] == pytest.approx(-alpha, abs=0.1)


def test_rescale_to_640_keeps_aspect_and_flags_enlarging():
    im, up = S.to_width_px(grey(1024, 1280, 10))
    assert im.shape == (512, 640, 3) and not up
    im, up = S.to_width_px(grey(288, 360, 10))
    assert im.shape == (512, 640, 3) and up
    assert S.image_stats(grey(160, 200, 10))["upscaled"] == 1
