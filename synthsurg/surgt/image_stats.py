"""Image statistics of one view, for comparing the look of our renders with real endoscopic video.

Pure numpy/OpenCV functions of an sRGB uint8 image in RGB channel order (OpenCV's readers give BGR:
convert with cv.cvtColor(im, cv.COLOR_BGR2RGB) first). Values are on the 0-255 sRGB code values as
stored, no linearisation. `image_stats` first brings the image to a common width (`to_width_px`,
640 px by default) so that a real 1280x1024 frame and a 400 px render are measured at the same scale.

  statistic               definition
  luma_mean, luma_std     mean and (population) std of Y = 0.299 R + 0.587 G + 0.114 B (Rec.601 luma on
                          sRGB code values 0-255), over all pixels
  lab_a_mean, lab_b_mean  means of a* and b* of CIELAB (D65) from cv.cvtColor(float32 RGB / 255,
                          COLOR_RGB2Lab): L* in 0-100, a*/b* in CIE units (red (255,0,0): 53.2, 80.1, 67.2)
  specular_fraction       share of pixels with V = max(R,G,B) >= 235 and S = (max - min) / max <= 0.25
                          (near-white highlights)
  red_dominant_fraction   share of pixels with R > G and R > B (strict; dark pixels are not excluded)
  grad_mean               mean over the interior pixels (1 px border left out) of sqrt(gx^2 + gy^2), gx, gy
                          = cv.Sobel(Y, ksize=3) unnormalised: a ramp rising s grey levels per px gives 8 s
  spectral_slope          least-squares slope of log10 power against log10 radial frequency of Y, mean
                          removed, 2D Hann window, |FFT|^2 averaged over rings one cycle per image wide
                          (frequency in cycles per min(H, W) px), fitted over 4 to 0.25 min(H, W) cycles
                          per image; natural images give about -2

The 640 px rescale: cv.INTER_AREA when shrinking, cv.INTER_LINEAR when enlarging (a source narrower
than 640 px: its gradient and spectrum at 640 px then come from interpolation, not from the scene, and
are not comparable); the height keeps the aspect ratio (rounded).
"""

from __future__ import annotations

import cv2 as cv
import numpy as np

WIDTH_PX = 640
LUMA_RGB = np.array([0.299, 0.587, 0.114], dtype=np.float32)  # Rec.601
SPECULAR_V_MIN = 235
SPECULAR_S_MAX = 0.25
SLOPE_BAND_LO_CYCLES = 4.0  # cycles per image (per min(H, W) px)
SLOPE_BAND_HI_FRAC = 0.25  # upper end: this share of min(H, W) cycles per image (half of Nyquist)


def to_width_px(rgb: np.ndarray, width_px: int = WIDTH_PX) -> tuple[np.ndarray, bool]:
    """(image resized to width_px keeping aspect, whether it was enlarged). Shrinks with INTER_AREA,
    enlarges with INTER_LINEAR, returns the image itself when it already has that width."""
    h, w = rgb.shape[:2]
    if w == width_px:
        return rgb, False
    size = (width_px, max(1, int(round(h * width_px / w))))
    interp = cv.INTER_AREA if w > width_px else cv.INTER_LINEAR
    return cv.resize(rgb, size, interpolation=interp), w < width_px


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Rec.601 luma Y (float32, 0-255) of an RGB uint8 image."""
    return rgb.astype(np.float32) @ LUMA_RGB


def luma_mean_std(rgb: np.ndarray) -> tuple[float, float]:
    y = luminance(rgb)
    return float(y.mean()), float(y.std())


def lab_ab_means(rgb: np.ndarray) -> tuple[float, float]:
    """Mean a* and b* (CIELAB, CIE units) via OpenCV's float conversion."""
    lab = cv.cvtColor(rgb.astype(np.float32) / 255.0, cv.COLOR_RGB2Lab)
    return float(lab[..., 1].mean()), float(lab[..., 2].mean())


def specular_fraction(rgb: np.ndarray, v_min: float = SPECULAR_V_MIN, s_max: float = SPECULAR_S_MAX) -> float:
    """Share of near-white highlight pixels: max(R,G,B) >= v_min and (max - min) / max <= s_max."""
    x = rgb.astype(np.float32)
    mx, mn = x.max(axis=2), x.min(axis=2)
    sat = (mx - mn) / np.maximum(mx, 1.0)
    return float(((mx >= v_min) & (sat <= s_max)).mean())


def red_dominant_fraction(rgb: np.ndarray) -> float:
    """Share of pixels whose red channel is strictly the largest."""
    r, g, b = (rgb[..., i].astype(np.int16) for i in range(3))
    return float(((r > g) & (r > b)).mean())


def grad_mean(y: np.ndarray) -> float:
    """Mean unnormalised Sobel 3x3 gradient magnitude of a luminance image, 1 px border left out."""
    y = np.asarray(y, dtype=np.float32)
    gx = cv.Sobel(y, cv.CV_32F, 1, 0, ksize=3)
    gy = cv.Sobel(y, cv.CV_32F, 0, 1, ksize=3)
    return float(np.sqrt(gx ** 2 + gy ** 2)[1:-1, 1:-1].mean())


def radial_power(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ring frequency in cycles per min(H, W) px, mean power) of a luminance image, mean removed and
    Hann-windowed; ring k holds the frequencies in [k - 0.5, k + 0.5)."""
    y = np.asarray(y, dtype=np.float64)
    h, w = y.shape
    win = np.outer(np.hanning(h), np.hanning(w))
    p = np.abs(np.fft.fft2((y - y.mean()) * win)) ** 2
    n = min(h, w)
    fy, fx = np.fft.fftfreq(h)[:, None], np.fft.fftfreq(w)[None, :]
    ring = np.rint(np.hypot(fy, fx) * n).astype(np.int64).ravel()
    count = np.bincount(ring)
    total = np.bincount(ring, weights=p.ravel())
    k = np.nonzero(count)[0]
    return k.astype(np.float64), total[k] / count[k]


def spectral_slope(y: np.ndarray, lo_cycles: float = SLOPE_BAND_LO_CYCLES, hi_frac: float = SLOPE_BAND_HI_FRAC) -> float:
    """Slope of log10 power against log10 frequency over [lo_cycles, hi_frac * min(H, W)] cycles per image."""
    f, p = radial_power(y)
    keep = (f >= lo_cycles) & (f <= hi_frac * min(np.shape(y))) & (p > 0)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log10(f[keep]), np.log10(p[keep]), 1)[0])


STAT_NAMES = ("luma_mean", "luma_std", "lab_a_mean", "lab_b_mean", "specular_fraction",
              "red_dominant_fraction", "grad_mean", "spectral_slope")


def image_stats(rgb: np.ndarray, width_px: int = WIDTH_PX) -> dict[str, float]:
    """All statistics of one RGB uint8 view after rescaling to width_px (see the module's table), plus
    "upscaled" (1.0 when the source was narrower than width_px)."""
    im, upscaled = to_width_px(rgb, width_px)
    y = luminance(im)
    a, b = lab_ab_means(im)
    return {
        "luma_mean": float(y.mean()),
        "luma_std": float(y.std()),
        "lab_a_mean": a,
        "lab_b_mean": b,
        "specular_fraction": specular_fraction(im),
        "red_dominant_fraction": red_dominant_fraction(im),
        "grad_mean": grad_mean(y),
        "spectral_slope": spectral_slope(y),
        "upscaled": float(upscaled),
    }
