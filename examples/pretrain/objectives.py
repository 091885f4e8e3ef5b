"""Training objectives of the learned arms, and the batches they are drawn from.

supervised  the positive control (Kubric -> TAP-Net at this scale): a GT track visible on frames t0 and
            t1 (1-24 frames apart); its feature on t0 is correlated over the head's window around its GT
            position on t1 (shifted by up to 6 px, as the head's last estimate is); the loss is the
            cross-entropy of the window's softmax against the GT cell plus the Huber error (in cells) of
            the soft-argmax: the head's own computation, trained end to end.
crw         the contrastive random walk (Jabri, Owens, Efros, NeurIPS 2020), written from the paper: the
            nodes of each frame of a short clip are its feature cells; transitions between neighbouring
            frames are softmax(x_t . x_{t+1} / tau) (tau 0.07), with edge dropout (a share of the
            transitions removed before the softmax); the walk goes forward through the clip and back
            (a palindrome), and the loss is the cross-entropy of each round trip of every length against
            the identity: a node must come back to itself. No ground truth is read.
            The identity shortcut is blocked as the paper does it, by making position carry no
            information: only interior cells are nodes (their 27 px receptive field lies wholly inside
            the crop, so no padding reaches them and a conv net's features there are translation
            equivariant), every frame of the clip is cropped at its own random offset (so a cell's
            place in the crop says nothing of where it was in the previous frame), and every frame gets
            its own colour jitter (so matching cannot rest on exact pixel values).
warp        known-warp self-supervision (the synthetic-warp correspondence signal of e.g. Kanazawa et al.
            2016 and Rocco et al. 2017): one rendered frame and a copy of it warped by a random warp that
            this code draws (rotation, scale, shift and a smooth elastic field), so the correspondence is
            known exactly without reading any ground truth; each image gets its own colour jitter, and
            the pair is trained with the supervised arm's loss (the head's own window softmax and
            soft-argmax). Collapse cannot pay: constant features give a uniform window softmax, whose
            cross-entropy is log K.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from examples.pretrain.model import RECEPTIVE_FIELD_PX, STRIDE_PX, sample_features, soft_argmax, \
    window_offsets_px, to_tensor

SUP_MAX_GAP = 24
SUP_POINTS = 48
SUP_SHIFT_PX = 6.0
SUP_RADIUS_CELLS = 4
SUP_TEMPERATURE = 0.05
CRW_TEMPERATURE = 0.07
CRW_EDGE_DROPOUT = 0.1
CRW_CROP_PX = 96
CRW_JITTER_PX = 8
CRW_LENGTH = 5
WARP_ROTATION_DEG = 20.0
WARP_SCALE = 0.2  # log-uniform in [1 / (1 + s), 1 + s]
WARP_SHIFT_PX = 8.0
WARP_ELASTIC_PX = 4.0  # peak displacement of the smooth field (a 4x4 grid of random vectors, upsampled)
WARP_MARGIN_PX = 4.0


def colour_jitter(x: torch.Tensor, rng: np.random.Generator, strength: float = 0.15) -> torch.Tensor:
    """Per image [B, 3, H, W]: a random brightness gain, per-channel gains and a contrast change."""
    b = x.shape[0]
    gain = torch.as_tensor(rng.uniform(1 - strength, 1 + strength, (b, 1, 1, 1)), dtype=x.dtype)
    chan = torch.as_tensor(rng.uniform(1 - strength / 2, 1 + strength / 2, (b, 3, 1, 1)), dtype=x.dtype)
    contrast = torch.as_tensor(rng.uniform(1 - strength, 1 + strength, (b, 1, 1, 1)), dtype=x.dtype)
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    return ((x - mean) * contrast + mean).mul(gain * chan).clamp(0, 1)


# --------------------------------------------------------------------------------------------------
# supervised


def supervised_batch(videos, rng: np.random.Generator, batch: int):
    """`batch` pairs (frame t0 [3, H, W], frame t1, points on t0 [M, 2], on t1 [M, 2]) from labelled videos."""
    out = []
    while len(out) < batch:
        v = videos[rng.integers(len(videos))]
        t = v.frames.shape[0]
        t0 = int(rng.integers(t))
        gap = int(rng.integers(1, SUP_MAX_GAP + 1)) * (1 if rng.random() < 0.5 else -1)
        t1 = t0 + gap
        if not 0 <= t1 < t:
            continue
        ok = np.flatnonzero(~v.occluded[:, t0] & ~v.occluded[:, t1])
        if len(ok) < 8:
            continue
        pick = rng.choice(ok, size=min(SUP_POINTS, len(ok)), replace=False)
        out.append((v.frames[t0], v.frames[t1], v.points[pick, t0], v.points[pick, t1]))
    return out


def supervised_loss(net, pairs, rng: np.random.Generator) -> torch.Tensor:
    dev = next(net.parameters()).device
    f0 = to_tensor(np.stack([p[0] for p in pairs]))
    f1 = to_tensor(np.stack([p[1] for p in pairs]))
    feats = net(colour_jitter(torch.cat([f0, f1]), rng).to(dev))
    b = len(pairs)
    off = window_offsets_px(SUP_RADIUS_CELLS).to(dev)
    losses = []
    for i, (_, _, p0, p1) in enumerate(pairs):
        p0 = torch.as_tensor(p0, device=dev)
        p1 = torch.as_tensor(p1, device=dev)
        q = sample_features(feats[i], p0)  # [M, C]
        centre = p1 + torch.as_tensor(rng.uniform(-SUP_SHIFT_PX, SUP_SHIFT_PX, p1.shape), dtype=torch.float32,
                                         device=dev)
        cand = sample_features(feats[b + i], centre[:, None, :] + off[None])  # [M, K, C]
        sim = torch.einsum("mkc,mc->mk", cand, q)
        pred = centre + soft_argmax(sim, off, SUP_TEMPERATURE)
        target = torch.cdist(p1[:, None, :] - centre[:, None, :], off[None]).squeeze(1).argmin(dim=-1)
        ce = F.cross_entropy(sim / SUP_TEMPERATURE, target)
        hub = F.smooth_l1_loss(pred / STRIDE_PX, p1 / STRIDE_PX)
        losses.append(ce + hub)
    return torch.stack(losses).mean()


# --------------------------------------------------------------------------------------------------
# contrastive random walk


def crw_batch(clips, rng: np.random.Generator, batch: int) -> torch.Tensor:
    """`batch` clips [B, L, 3, crop, crop]: L frames `gap` (1-3) apart, each cropped at its own offset
    (within CRW_JITTER_PX of the clip's crop), colour-jittered per frame, flipped per clip."""
    out = []
    c = CRW_CROP_PX
    for _ in range(batch):
        frames = clips[rng.integers(len(clips))]
        t, h, w = frames.shape[:3]
        gap = int(rng.integers(1, 4))
        t0 = int(rng.integers(0, max(1, t - gap * (CRW_LENGTH - 1))))
        idx = [min(t - 1, t0 + k * gap) for k in range(CRW_LENGTH)]
        j = CRW_JITTER_PX
        y0 = int(rng.integers(j, max(j + 1, h - c - j + 1)))
        x0 = int(rng.integers(j, max(j + 1, w - c - j + 1)))
        crops = []
        for f in idx:
            dy, dx = rng.integers(-j, j + 1, 2)
            y, x = int(np.clip(y0 + dy, 0, h - c)), int(np.clip(x0 + dx, 0, w - c))
            crops.append(frames[f, y:y + c, x:x + c])
        clip = np.stack(crops)
        if rng.random() < 0.5:
            clip = clip[:, :, ::-1]
        out.append(colour_jitter(to_tensor(clip), rng))
    return torch.stack(out)


def interior_cells(crop_px: int) -> slice:
    """The feature cells whose receptive field lies inside a crop_px crop (no padding reaches them)."""
    half = RECEPTIVE_FIELD_PX // 2
    lo = -(-half // STRIDE_PX)
    hi = (crop_px - 1 - half) // STRIDE_PX
    return slice(lo, hi + 1)


def crw_loss(net, clips: torch.Tensor, rng: np.random.Generator, node_step: int = 1) -> torch.Tensor:
    """The palindrome random-walk loss of clips [B, L, 3, c, c] (module docstring)."""
    b, length = clips.shape[:2]
    feats = net(clips.flatten(0, 1))  # [B L, C, h, w]
    s = interior_cells(clips.shape[-1])
    nodes = feats[:, :, s, s][:, :, ::node_step, ::node_step]
    x = nodes.flatten(2).transpose(1, 2).reshape(b, length, -1, feats.shape[1])  # [B, L, n, C]
    n = x.shape[2]
    gen = torch.Generator().manual_seed(int(rng.integers(2**31)))

    def step(a, c):
        logits = torch.einsum("bic,bjc->bij", a, c) / CRW_TEMPERATURE
        drop = (torch.rand(logits.shape, generator=gen) < CRW_EDGE_DROPOUT).to(logits.device)
        return torch.softmax(logits.masked_fill(drop, -1e4), dim=-1)

    fwd = [step(x[:, k], x[:, k + 1]) for k in range(length - 1)]
    bwd = [step(x[:, k + 1], x[:, k]) for k in range(length - 1)]
    losses = []
    walk = None
    eye = torch.arange(n, device=x.device).repeat(b)
    for k in range(length - 1):
        walk = fwd[k] if walk is None else walk @ fwd[k]
        round_trip = walk
        for j in range(k, -1, -1):
            round_trip = round_trip @ bwd[j]
        losses.append(F.nll_loss(torch.log(round_trip.reshape(b * n, n) + 1e-20), eye))
    return torch.stack(losses).mean()


# --------------------------------------------------------------------------------------------------
# known warp


def warp_field(h: int, w: int, rng: np.random.Generator, rotation_deg: float = WARP_ROTATION_DEG,
               scale: float = WARP_SCALE, shift_px: float = WARP_SHIFT_PX, elastic_px: float = WARP_ELASTIC_PX
               ) -> np.ndarray:
    """A random warp as a map [h, w, 2]: for each pixel (x, y) of the warped image, the (x, y) position in
    the source image it is taken from (an affine map about the centre plus a smooth elastic field)."""
    a = np.deg2rad(rng.uniform(-rotation_deg, rotation_deg))
    k = np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale)))
    m = k * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    c = np.array([(w - 1) / 2, (h - 1) / 2], np.float32)
    src = (np.stack([xs, ys], -1) - c) @ m.T.astype(np.float32) + c + rng.uniform(-shift_px, shift_px, 2)
    coarse = torch.as_tensor(rng.uniform(-elastic_px, elastic_px, (1, 2, 4, 4)), dtype=torch.float32)
    field = F.interpolate(coarse, size=(h, w), mode="bicubic", align_corners=True)[0].permute(1, 2, 0).numpy()
    return (src + field).astype(np.float32)


def apply_warp(frame_rgb_u8: np.ndarray, src_xy_px: np.ndarray) -> np.ndarray:
    """The frame [H, W, 3] sampled bilinearly at src_xy_px [h, w, 2] (pixel centres at integers; black
    outside): warped[y, x] = frame(src_xy_px[y, x])."""
    h, w = frame_rgb_u8.shape[:2]
    img = to_tensor(frame_rgb_u8[None])
    g = torch.as_tensor(src_xy_px)
    grid = torch.stack([2 * g[..., 0] / (w - 1) - 1, 2 * g[..., 1] / (h - 1) - 1], -1)[None]
    out = F.grid_sample(img, grid, mode="bilinear", padding_mode="zeros", align_corners=True)[0]
    return (out.permute(1, 2, 0).numpy() * 255).round().clip(0, 255).astype(np.uint8)


def warp_batch(clips, rng: np.random.Generator, batch: int):
    """`batch` pairs in supervised_batch's form (source frame, warped frame, points on the source, the same
    points on the warped frame) from unlabelled frame arrays [T, H, W, 3]: the points are SUP_POINTS
    random pixels of the warped frame whose source lies at least WARP_MARGIN_PX inside the frame."""
    out = []
    while len(out) < batch:
        frames = clips[rng.integers(len(clips))]
        frame = frames[rng.integers(frames.shape[0])]
        h, w = frame.shape[:2]
        src = warp_field(h, w, rng)
        inside = ((src[..., 0] >= WARP_MARGIN_PX) & (src[..., 0] <= w - 1 - WARP_MARGIN_PX)
                  & (src[..., 1] >= WARP_MARGIN_PX) & (src[..., 1] <= h - 1 - WARP_MARGIN_PX))
        ys, xs = np.nonzero(inside)
        if len(ys) < SUP_POINTS:
            continue
        pick = rng.choice(len(ys), SUP_POINTS, replace=False)
        p1 = np.stack([xs[pick], ys[pick]], -1).astype(np.float32)
        out.append((frame, apply_warp(frame, src), src[ys[pick], xs[pick]], p1))
    return out
