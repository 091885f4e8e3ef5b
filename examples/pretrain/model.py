"""The shared encoder, the identity-feature control, and the weightless tracking head.

Encoder: five 3x3 convs (3-32 s2, 32-32, 32-64 s2, 64-64, 64-64, ReLU between) and a 1x1 projection,
106k parameters, stride 4, receptive field 27 px; features L2-normalised per cell. Feature cell (i, j)
is centred on pixel (x, y) = (4 j, 4 i) (OpenCV convention, pixel centres at integers): a stride-2 conv
with padding 1 centres output i on input 2 i.

Head (no weights): a query's feature is sampled (bilinearly) on its query frame; on each later frame
the query feature is correlated with the features in a (2 r + 1)^2 window of cells around the point's
last position, the new position is the soft-argmax (softmax of similarity / temperature), and the point
is predicted occluded where the best similarity in the window is below a threshold. The position
always follows the soft-argmax (occluded or not), so the threshold can be tuned after a run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

STRIDE_PX = 4
RECEPTIVE_FIELD_PX = 27
MEAN_RGB = (0.45, 0.35, 0.30)


class Encoder(nn.Module):
    """RGB [B, 3, H, W] in 0..1 -> L2-normalised features [B, 64, ceil(H/4), ceil(W/4)]."""

    def __init__(self, dim: int = 64):
        super().__init__()
        chans = [(3, 32, 2), (32, 32, 1), (32, 64, 2), (64, 64, 1), (64, 64, 1)]
        layers: list[nn.Module] = []
        for i, (a, b, s) in enumerate(chans):
            layers += [nn.Conv2d(a, b, 3, stride=s, padding=1), nn.ReLU(inplace=True)]
        layers.append(nn.Conv2d(64, dim, 1))
        self.net = nn.Sequential(*layers)
        self.register_buffer("mean", torch.tensor(MEAN_RGB).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.net(rgb - self.mean), dim=1)


class IdentityFeatures(nn.Module):
    """The control: no learning. The image averaged over 4x4 px cells (stride 4), each cell's 7x7
    neighbourhood of cells (28 px, the encoder's receptive field) as a vector, mean-subtracted per
    channel and L2-normalised: correlating two is normalised cross-correlation of RGB patches."""

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        b, _, h, w = rgb.shape
        hf, wf = -(-h // STRIDE_PX), -(-w // STRIDE_PX)
        cells = F.interpolate(rgb, size=(hf, wf), mode="area") if (h % 4 == 0 and w % 4 == 0) else \
            F.adaptive_avg_pool2d(rgb, (hf, wf))
        patches = F.unfold(F.pad(cells, (3, 3, 3, 3), mode="replicate"), 7)  # [B, 3*49, hf*wf]
        patches = patches.view(b, 3, 49, hf * wf)
        patches = patches - patches.mean(dim=2, keepdim=True)
        return F.normalize(patches.reshape(b, 3 * 49, hf, wf), dim=1)


def n_parameters(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


def to_tensor(frames_rgb_u8: np.ndarray) -> torch.Tensor:
    """uint8 [T, H, W, 3] RGB -> float [T, 3, H, W] in 0..1."""
    return torch.from_numpy(np.ascontiguousarray(frames_rgb_u8)).permute(0, 3, 1, 2).float().div_(255.0)


@torch.no_grad()
def encode_frames(net: nn.Module, frames_rgb_u8: np.ndarray, batch: int = 16, device: str = "cpu") -> torch.Tensor:
    """Features [T, C, Hf, Wf] of a clip, a few frames at a time."""
    out = [net(to_tensor(frames_rgb_u8[i:i + batch]).to(device)).cpu() for i in range(0, len(frames_rgb_u8), batch)]
    return torch.cat(out)


# --------------------------------------------------------------------------------------------------
# Head


@dataclass(frozen=True)
class HeadConfig:
    temperature: float = 0.05
    radius_cells: int = 4
    threshold: float = 0.5  # predicted occluded where the best similarity in the window is below this


def sample_features(feat: torch.Tensor, xy_px: torch.Tensor) -> torch.Tensor:
    """Bilinear features [..., C] of one map [C, Hf, Wf] at pixel positions [..., 2] (x, y); zeros outside."""
    c, hf, wf = feat.shape
    u = xy_px / STRIDE_PX
    grid = torch.stack([2 * u[..., 0] / max(wf - 1, 1) - 1, 2 * u[..., 1] / max(hf - 1, 1) - 1], dim=-1)
    flat = grid.reshape(1, 1, -1, 2)
    s = F.grid_sample(feat[None], flat, mode="bilinear", padding_mode="zeros", align_corners=True)  # [1, C, 1, M]
    return s[0, :, 0].T.reshape(*xy_px.shape[:-1], c)


def window_offsets_px(radius_cells: int) -> torch.Tensor:
    """[(2 r + 1)^2, 2] (dx, dy) pixel offsets of the window's cells, row-major."""
    r = torch.arange(-radius_cells, radius_cells + 1, dtype=torch.float32) * STRIDE_PX
    dy, dx = torch.meshgrid(r, r, indexing="ij")
    return torch.stack([dx.reshape(-1), dy.reshape(-1)], dim=-1)


def soft_argmax(sim: torch.Tensor, offsets_px: torch.Tensor, temperature: float) -> torch.Tensor:
    """Expected offset [..., 2] under softmax(sim / temperature) over the window [..., K]."""
    w = torch.softmax(sim / temperature, dim=-1)
    return w @ offsets_px


def head_step(feat: torch.Tensor, query_feat: torch.Tensor, last_xy_px: torch.Tensor, cfg: HeadConfig,
              offsets_px: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """One frame: (new positions [N, 2] px, best similarity [N]) from the frame's features [C, Hf, Wf],
    the queries' features [N, C] and their last positions [N, 2]. The window's similarities are the
    query's correlation map sampled bilinearly (the same as correlating bilinearly sampled features)."""
    off = window_offsets_px(cfg.radius_cells) if offsets_px is None else offsets_px
    c, hf, wf = feat.shape
    corr = (query_feat @ feat.reshape(c, -1)).reshape(-1, 1, hf, wf)  # [N, 1, Hf, Wf]
    u = (last_xy_px[:, None, :] + off[None]) / STRIDE_PX  # [N, K, 2] in cells
    grid = torch.stack([2 * u[..., 0] / max(wf - 1, 1) - 1, 2 * u[..., 1] / max(hf - 1, 1) - 1], dim=-1)
    sim = F.grid_sample(corr, grid[:, None], mode="bilinear", padding_mode="zeros", align_corners=True)[:, 0, 0]
    new = last_xy_px + soft_argmax(sim, off, cfg.temperature)
    h, w = hf * STRIDE_PX, wf * STRIDE_PX
    new = torch.stack([new[:, 0].clamp(0, w - 1), new[:, 1].clamp(0, h - 1)], dim=-1)
    return new, sim.max(dim=-1).values


@torch.no_grad()
def track_clip(feats: torch.Tensor, query_xy_px: np.ndarray, query_frame: np.ndarray, cfg: HeadConfig
               ) -> tuple[np.ndarray, np.ndarray]:
    """Every query through a clip's features [T, C, Hf, Wf] (query i from frame query_frame[i] at
    query_xy_px[i]): positions [N, T, 2] (NaN before the query frame, the query point on it) and the best
    window similarity [N, T] (+inf on the query frame, -inf before), as a streaming tracker gives them."""
    t = feats.shape[0]
    n = len(query_xy_px)
    pos = np.full((n, t, 2), np.nan, np.float32)
    best = np.full((n, t), -np.inf, np.float32)
    qf = np.asarray(query_frame, np.int64)
    qxy = torch.as_tensor(np.asarray(query_xy_px, np.float32))
    qfeat = torch.zeros(n, feats.shape[1])
    last = qxy.clone()
    off = window_offsets_px(cfg.radius_cells)
    for f in range(t):
        start = np.flatnonzero(qf == f)
        if len(start):
            ix = torch.as_tensor(start)
            qfeat[ix] = sample_features(feats[f], qxy[ix])
            pos[start, f] = qxy[ix].numpy()
            best[start, f] = np.inf
        live = np.flatnonzero(qf < f)
        if len(live):
            ix = torch.as_tensor(live)
            new, sim = head_step(feats[f], qfeat[ix], last[ix], cfg, off)
            last[ix] = new
            pos[live, f] = new.numpy()
            best[live, f] = sim.numpy()
    return pos, best


# --------------------------------------------------------------------------------------------------
# Checkpoints


def save_checkpoint(path: Path, net: Encoder, head: HeadConfig, meta: dict) -> None:
    """Weights as float16 (a few hundred KB), the tuned head and what made it; written atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    state = {k: v.half() for k, v in net.state_dict().items()}
    torch.save({"format": "synthsurg-point-encoder-1", "state": state, "head": asdict(head), "meta": meta}, tmp)
    tmp.replace(path)


def load_checkpoint(path: Path) -> tuple[Encoder, HeadConfig, dict]:
    """(encoder in eval mode, head, meta); a missing or foreign file raises ValueError naming it."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: checkpoint not found")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        raise ValueError(f"{path}: not a readable checkpoint ({type(e).__name__})") from None
    if not isinstance(ck, dict) or ck.get("format") != "synthsurg-point-encoder-1":
        raise ValueError(f"{path}: not a synthsurg point-encoder checkpoint")
    net = Encoder()
    try:
        net.load_state_dict({k: v.float() for k, v in ck["state"].items()})
        head = HeadConfig(**ck["head"])
    except (RuntimeError, TypeError, KeyError) as e:
        raise ValueError(f"{path}: weights do not fit the encoder ({type(e).__name__})") from None
    return net.eval(), head, dict(ck.get("meta", {}))
