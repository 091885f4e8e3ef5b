"""A shallow conv feature net under a differentiable correlation filter (DCFNet-style).

The filter is the closed-form ridge regression of a linear-kernel correlation filter, solved in the
Fourier domain, so gradients reach the features through the solve (Wang et al., DCFNet 2017, and the
UDT tracker, CVPR 2019, which trains the same head without labels).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

from synthsurg.errors import InputError


@dataclass(frozen=True)
class DCFConfig:
    """Crop and filter settings shared by training and tracking."""

    crop_px: int = 48  # side of the square network input
    channels: int = 16  # feature channels
    label_sigma_px: float = 2.0  # Gaussian label std on the crop
    ridge: float = 1e-4  # ridge regularisation lambda of the filter solve


class FeatureNet(nn.Module):
    """Two 3x3 convolutions, stride 1, then each pixel's feature vector scaled to unit length (UDT's light
    net normalises with LRN; a per-pixel L2 norm does the same job at a sixth of the CPU time here)."""

    def __init__(self, channels: int = 32):
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(3, channels, 3, padding=1), nn.ReLU(inplace=True),
            nn.Conv2d(channels, channels, 3, padding=1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (B, 3, H, W) float in [0, 1] RGB -> (B, C, H, W)."""
        f = self.body(x - 0.5)
        return f / (f.pow(2).sum(1, keepdim=True) + 1e-6).sqrt()


def cosine_window(n: int) -> torch.Tensor:
    """(n, n) Hann window: suppresses the circular-correlation wrap at the crop borders."""
    w = torch.hann_window(n, periodic=False)
    return w[:, None] * w[None, :]


def gaussian_label(n: int, sigma_px: float, centre: torch.Tensor | None = None) -> torch.Tensor:
    """(n, n) Gaussian peaked at the crop centre, or (B, n, n) peaked at `centre` (B, 2) (dy, dx) px off the
    centre; circularly shifted so that zero displacement is at index (0, 0), as the FFT correlation wants."""
    idx = torch.arange(n, dtype=torch.float32)
    d = idx - n // 2
    if centre is None:
        g = torch.exp(-(d[:, None] ** 2 + d[None, :] ** 2) / (2 * sigma_px ** 2))
        return torch.roll(g, shifts=(-(n // 2), -(n // 2)), dims=(0, 1))
    # circular distance from each pixel to each sample's peak
    dy = d[None, :, None] - centre[:, 0, None, None]
    dx = d[None, None, :] - centre[:, 1, None, None]
    dy = torch.remainder(dy + n / 2, n) - n / 2
    dx = torch.remainder(dx + n / 2, n) - n / 2
    g = torch.exp(-(dy ** 2 + dx ** 2) / (2 * sigma_px ** 2))
    return torch.roll(g, shifts=(-(n // 2), -(n // 2)), dims=(1, 2))


def solve_filter(feat: torch.Tensor, label: torch.Tensor, ridge: float) -> torch.Tensor:
    """Ridge-regression correlation filter in the Fourier domain. feat (B, C, H, W) windowed features,
    label (H, W) or (B, H, W) -> alpha_f (B, 1, H, W//2+1) complex, the dual coefficients; with the
    template spectrum this is the whole model (DCFNet's linear kernel)."""
    xf = torch.fft.rfft2(feat)
    kxx = (xf * xf.conj()).real.sum(1, keepdim=True) / feat[0].numel()
    yf = torch.fft.rfft2(label if label.dim() == 3 else label[None])[:, None]
    return yf / (kxx + ridge)


def respond(template_f: torch.Tensor, alpha_f: torch.Tensor, search: torch.Tensor) -> torch.Tensor:
    """Response map (B, H, W) of the filter (template spectrum (B, C, H, W//2+1), alpha_f) on windowed search
    features; its peak index is the displacement of the target (circular, index 0 = no motion)."""
    zf = torch.fft.rfft2(search)
    kzx = (zf * template_f.conj()).sum(1, keepdim=True) / search[0].numel()
    return torch.fft.irfft2(kzx * alpha_f, s=search.shape[-2:])[:, 0]


class DCFNet(nn.Module):
    """Feature net + correlation filter: track(template crop, search crop) -> response map."""

    def __init__(self, config: DCFConfig = DCFConfig()):
        super().__init__()
        self.config = config
        self.features = FeatureNet(config.channels)
        self.register_buffer("window", cosine_window(config.crop_px), persistent=False)
        self.register_buffer("label", gaussian_label(config.crop_px, config.label_sigma_px), persistent=False)

    def embed(self, crops: torch.Tensor) -> torch.Tensor:
        """(B, 3, n, n) float [0, 1] -> windowed features (B, C, n, n)."""
        return self.features(crops) * self.window

    def track(self, template: torch.Tensor, label: torch.Tensor, search: torch.Tensor) -> torch.Tensor:
        """Filter learned on windowed template features with `label`, applied to windowed search features."""
        alpha_f = solve_filter(template, label, self.config.ridge)
        return respond(torch.fft.rfft2(template), alpha_f, search)


def peak_offset_px(response: torch.Tensor) -> torch.Tensor:
    """(B, n, n) response -> (B, 2) (dy, dx) of its maximum, in [-n/2, n/2) crop pixels."""
    b, n, _ = response.shape
    flat = response.reshape(b, -1).argmax(1)
    off = torch.stack([flat // n, flat % n], 1).float()
    return torch.where(off >= n / 2, off - n, off)


def subpixel_peak_px(response: torch.Tensor) -> torch.Tensor:
    """(B, n, n) response -> (B, 2) (dy, dx) of its maximum refined by a parabola through the peak and its
    two neighbours on each axis (circular), so that a coarse crop does not quantise the motion."""
    b, n, _ = response.shape
    flat = response.reshape(b, -1).argmax(1)
    iy, ix = flat // n, flat % n
    r = torch.arange(b)
    out = []
    for i, (prev, nxt) in ((iy, (response[r, (iy - 1) % n, ix], response[r, (iy + 1) % n, ix])),
                           (ix, (response[r, iy, (ix - 1) % n], response[r, iy, (ix + 1) % n]))):
        c = response[r, iy, ix]
        den = prev - 2 * c + nxt
        delta = torch.where(den < 0, 0.5 * (prev - nxt) / den.clamp(max=-1e-12), torch.zeros_like(c))
        out.append(i.float() + delta.clamp(-0.5, 0.5))
    off = torch.stack(out, 1)
    return torch.where(off >= n / 2, off - n, off)


def save_checkpoint(path, net: DCFNet, meta: dict) -> None:
    import dataclasses

    torch.save({"state": net.state_dict(), "config": dataclasses.asdict(net.config), "meta": meta}, path)


def load_checkpoint(path, map_location: str = "cpu") -> DCFNet:
    blob = torch.load(path, map_location=map_location, weights_only=True)
    net = DCFNet(DCFConfig(**blob["config"]))
    net.load_state_dict(blob["state"])
    return net.eval()


def load_net(spec: str, env: str = "SYNTHSURG_UDT_CHECKPOINT") -> DCFNet:
    """A checkpoint path, or `random` for the untrained net (seed 0); a missing file is an InputError."""
    torch.set_num_threads(1)
    if spec == "random":
        return random_net(0)
    path = Path(spec)
    if not path.is_file():
        raise InputError(f"UDT checkpoint {path}: file not found (set ${env}, or train one: "
                         "python -m examples.pretrain.train DATASET --out FILE)")
    return load_checkpoint(path)


def random_net(seed: int = 0, config: DCFConfig = DCFConfig()) -> DCFNet:
    """The untrained baseline: PyTorch's default init under a fixed seed."""
    torch.manual_seed(seed)
    return DCFNet(config).eval()


__all__ = ["DCFConfig", "DCFNet", "FeatureNet", "gaussian_label", "peak_offset_px", "subpixel_peak_px", "solve_filter", "respond",
           "save_checkpoint", "load_checkpoint", "load_net", "random_net"]
