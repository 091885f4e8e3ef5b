"""Endoscope image formation after the render, on 8-bit sRGB views: vignetting, smoke, sensor noise,
interlacing, and lens distortion (a remap of the ideal render into the raw view). Auto-exposure
steers the exposure the renderer tone-maps with, from the last frame's brightness.

Pure functions of (image, parameters, frame-seeded generator): the same seed gives the same frames.
"""

from __future__ import annotations

from functools import cache
from statistics import NormalDist

import cv2 as cv
import numpy as np

from synthsurg.spec import OpticsSpec
from synthsurg.format.video import stack_stereo
from synthsurg.world.rig import IdealView
from synthsurg.world.smoke import smoke_density


def distort(ideal: np.ndarray, view: IdealView) -> np.ndarray:
    """Raw (distorted) view from the ideal pinhole render: each raw pixel samples its ray's ideal pixel."""
    if view.map_x is None:
        return ideal
    return cv.remap(ideal, view.map_x, view.map_y, cv.INTER_LINEAR, borderMode=cv.BORDER_REPLICATE)


def vignette_gain(width_px: int, height_px: int, strength: float) -> np.ndarray:
    """(H, W, 1) gain: 1 at the centre, 1 - strength at the corners, cos^4-like in between."""
    jj, ii = np.meshgrid(np.linspace(-1, 1, width_px), np.linspace(-1, 1, height_px))
    r2 = (jj ** 2 + ii ** 2) / 2  # 0 at the centre, 1 at the corners
    return (1 - strength * r2 ** 1.5).astype(np.float32)[..., None]


def smoke_layer(width_px: int, height_px: int, t_s: float, seed_rng: np.random.Generator) -> np.ndarray:
    """(H, W, 1) haze density over the image (a row of x against a column of y: each blob is an outer product)."""
    x = np.arange(width_px, dtype=np.float32)[None, :] / width_px
    y = np.arange(height_px, dtype=np.float32)[:, None] / height_px
    return smoke_density(x, y, t_s, seed_rng)[..., None]


NOISE_LEVELS = 1 << 16  # values of the sensor noise's standard normal


@cache
def normal_quantiles() -> np.ndarray:
    """(65536,) float32: the standard normal's quantiles at the middles of 65536 equal steps of probability, a
    standard normal to within its tails beyond 4.3 sigma (variance 0.99998)."""
    inverse = NormalDist().inv_cdf
    return np.array([inverse((i + 0.5) / NOISE_LEVELS) for i in range(NOISE_LEVELS)], np.float32)


def standard_normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Standard normal float32 draws by inverse transform from 16 random bits each: four times faster than
    Generator.standard_normal, which made the sensor noise the largest cost of the image formation."""
    return normal_quantiles()[rng.integers(0, NOISE_LEVELS, shape, dtype=np.uint16)]


def apply_effects(img: np.ndarray, spec: OpticsSpec, noise_rng: np.random.Generator, vignette: np.ndarray | None,
                  haze: np.ndarray | None) -> np.ndarray:
    """One 8-bit view -> the endoscope's 8-bit view (before the lens remap); haze: (H, W, 1) smoke density."""
    if not (spec.vignetting or spec.smoke or spec.noise_levels):
        return img
    x = img.astype(np.float32)  # in place from here on: a frame's worth of temporaries costs as much as the maths
    gain = vignette if haze is None else (1 - haze) if vignette is None else vignette * (1 - haze)
    if gain is not None:
        x *= gain
    if haze is not None:
        x += 200.0 * haze  # bright grey, scattering the scope light
    if spec.noise_levels:
        # shot noise grows with the signal, read noise does not; std = noise_levels at mid grey (128)
        noise = np.maximum(x, 0)
        noise *= 0.91 / 128
        noise += 0.09
        np.sqrt(noise, out=noise)
        draws = standard_normal(noise_rng, x.shape)
        draws *= spec.noise_levels
        noise *= draws
        x += noise
    x += 0.5
    return np.clip(x, 0, 255, out=x).astype(np.uint8)


def interlace(current: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Even rows of this frame, odd rows of the previous one (the first frame is left as it is)."""
    if previous is None:
        return current
    out = current.copy()
    out[1::2] = previous[1::2]
    return out


def next_exposure(exposure: float, img_srgb8: np.ndarray, spec: OpticsSpec) -> float:
    """Auto-exposure: move the exposure towards the one that would give the target mean brightness."""
    if not spec.auto_exposure:
        return exposure
    # the mean in whole levels: an exposure that followed the exact mean would carry any one-level change of a
    # pixel into every later frame
    mean = max(round(float(img_srgb8.mean())) / 255, 1e-3)
    # sRGB ~ linear^(1/2.2): a brightness ratio r needs an exposure ratio r^2.2
    wanted = exposure * (spec.exposure_target / mean) ** 2.2
    return float(np.clip(exposure * (wanted / exposure) ** spec.exposure_speed, 0.05, 50))


class Endoscope:
    """One video's image formation, frame by frame in order: effects on each 8-bit view, the lens
    remap, stacking, interlacing. Noise draws from a generator per frame, so it is reproducible."""

    def __init__(self, spec: OpticsSpec, views: tuple[IdealView, IdealView], stack: str, width_px: int,
                 height_px: int, fps_hz: float, noise_rng, smoke_seed: int):
        self.spec = spec
        self.views = views
        self.stack = stack
        self.fps_hz = fps_hz
        self.noise_rng = noise_rng  # frame -> np.random.Generator
        self.smoke_seed = smoke_seed
        self.vignette = vignette_gain(width_px, height_px, spec.vignetting) if spec.vignetting else None
        self._last: np.ndarray | None = None

    def __call__(self, item: tuple[int, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        f, pair = item
        rng = self.noise_rng(f)
        haze = None
        if self.spec.smoke:  # one layer for both views
            h, w = pair[0].shape[:2]
            haze = self.spec.smoke * smoke_layer(w, h, f / self.fps_hz, np.random.default_rng(self.smoke_seed))
        raw = [distort(apply_effects(img, self.spec, rng, self.vignette, haze), view)
               for img, view in zip(pair, self.views)]
        frame = stack_stereo(*raw, self.stack)
        if self.spec.interlace:
            frame, self._last = interlace(frame, self._last), frame
        return frame
