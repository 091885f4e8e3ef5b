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
