"""Train the feature net without labels: forward-backward tracking consistency (UDT, Wang et al. CVPR 2019).

    python -m examples.pretrain.train DATASET [DATASET ...] --out udt.pt [--videos N] [--iters K]

For each triplet of same-place crops (frames t, t+a, t+a+b; see data.py): a filter learned on crop t with
the centred Gaussian label tracks forward to t+a and on to t+a+b, each step's response peak becoming a
Gaussian pseudo-label; a filter learned on the last crop with its pseudo-label then tracks back to t.
The loss is the squared distance between that backward response and the initial label (the pair
t -> t+a -> t is scored the same way). As in UDT, samples are weighted by how far the forward
pseudo-labels moved (a static crop teaches nothing) and the least consistent 10% of each batch are
dropped (occlusions, tools, crops that left the tissue). No ground truth is read.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from examples.pretrain.data import PoolConfig, build_pool, dataset_videos
from examples.pretrain.model import DCFConfig, DCFNet, gaussian_label, peak_offset_px, save_checkpoint
from synthsurg.errors import InputError


@dataclass(frozen=True)
class TrainConfig:
    iters: int = 600
    batch: int = 16
    lr: float = 1e-3
    weight_decay: float = 5e-5
    drop_fraction: float = 0.1  # least consistent share of a batch left out of the loss
    seed: int = 0


def consistency_loss(net: DCFNet, crops: torch.Tensor, drop_fraction: float = 0.1) -> torch.Tensor:
    """crops (B, 3 frames, 3, n, n) float [0, 1] -> the batch's weighted forward-backward loss (scalar)."""
    cfg = net.config
    b = crops.shape[0]
    feats = net.embed(crops.reshape(b * 3, *crops.shape[2:])).reshape(b, 3, cfg.channels, cfg.crop_px, cfg.crop_px)
    f0, f1, f2 = feats[:, 0], feats[:, 1], feats[:, 2]
    y0 = net.label
    r1 = net.track(f0, y0, f1)
    with torch.no_grad():
        p1 = peak_offset_px(r1)
        y1 = gaussian_label(cfg.crop_px, cfg.label_sigma_px, p1)
    r2 = net.track(f1, y1, f2)
    with torch.no_grad():
        y2 = gaussian_label(cfg.crop_px, cfg.label_sigma_px, peak_offset_px(r2))  # absolute: y1 was placed at p1
    back_pair = net.track(f1, y1, f0)
    back_triplet = net.track(f2, y2, f0)
    per_sample = ((back_pair - y0) ** 2).mean((1, 2)) + ((back_triplet - y0) ** 2).mean((1, 2))
    with torch.no_grad():  # UDT's motion weight: samples whose pseudo-labels moved count more
        motion = ((y1 - y0) ** 2).sum((1, 2)) + ((y2 - y1) ** 2).sum((1, 2))
        weight = motion / motion.sum().clamp_min(1e-12) * b
        weight = torch.where(motion.sum() > 0, weight, torch.ones_like(weight))
        keep = torch.ones(b, dtype=torch.bool)
        n_drop = int(drop_fraction * b)
        if n_drop:
            keep[per_sample.argsort(descending=True)[:n_drop]] = False
    return (per_sample * weight * keep).sum() / keep.sum()


def _flip_time(crops: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    """Augmentation: reverse half the triplets in time and mirror half left-right."""
    b = crops.shape[0]
    rev = torch.from_numpy(rng.random(b) < 0.5)
    crops = torch.where(rev[:, None, None, None, None], crops.flip(1), crops)
    mir = torch.from_numpy(rng.random(b) < 0.5)
    return torch.where(mir[:, None, None, None, None], crops.flip(-1), crops)


def train(pool: np.ndarray, cfg: TrainConfig = TrainConfig(), net_config: DCFConfig = DCFConfig(),
          device: str = "cpu", log=print) -> tuple[DCFNet, list[float]]:
    """Trains a fresh net (seeded) on a pool of uint8 triplets; returns it and the per-iteration losses."""
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    net = DCFNet(net_config).to(device).train()
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    data = torch.from_numpy(pool)
    losses = []
    t0 = time.perf_counter()
    for it in range(cfg.iters):
        idx = torch.from_numpy(rng.integers(0, len(data), size=min(cfg.batch, len(data))))
        crops = _flip_time(data[idx], rng).to(device).float() / 255.0
        loss = consistency_loss(net, crops, cfg.drop_fraction)
        if not torch.isfinite(loss):
            raise RuntimeError(f"iteration {it}: loss is {loss.item()}")
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
        if log and (it % 100 == 0 or it == cfg.iters - 1):
            log(f"iter {it:5d}  loss {np.mean(losses[-100:]):.6f}  {time.perf_counter() - t0:.0f} s")
    return net.eval(), losses


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m examples.pretrain.train", description=__doc__.split("\n")[0])
    p.add_argument("datasets", nargs="+", type=Path, help="SurgT-format dataset folders (only images are read)")
    p.add_argument("--out", type=Path, required=True, help="checkpoint file to write")
    p.add_argument("--videos", type=int, help="use the first N videos (over the datasets, in config order)")
    p.add_argument("--iters", type=int, default=TrainConfig.iters)
    p.add_argument("--batch", type=int, default=TrainConfig.batch)
    p.add_argument("--lr", type=float, default=TrainConfig.lr)
    p.add_argument("--per-video", type=int, default=PoolConfig.per_video, help="triplets drawn per video")
    p.add_argument("--max-frames", type=int, help="decode at most this many frames per video")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    try:
        videos = [v for d in a.datasets for v in dataset_videos(d)]
        if a.videos is not None:
            if a.videos > len(videos):
                raise InputError(f"asked for {a.videos} videos, the datasets have {len(videos)}")
            videos = videos[:a.videos]
        t0 = time.perf_counter()
        pool = build_pool(videos, a.seed, PoolConfig(per_video=a.per_video), a.max_frames)
        t_data = time.perf_counter() - t0
        print(f"{len(videos)} videos, {len(pool)} triplets, {t_data:.0f} s to decode and crop")
        cfg = TrainConfig(iters=a.iters, batch=a.batch, lr=a.lr, seed=a.seed)
        net, losses = train(pool, cfg, device=a.device)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    a.out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(a.out, net.cpu(), {"videos": len(videos), "datasets": [str(d) for d in a.datasets],
                                       "iters": a.iters, "batch": a.batch, "seed": a.seed, "wall_s": round(wall, 1),
                                       "loss_first100": float(np.mean(losses[:100])),
                                       "loss_last100": float(np.mean(losses[-100:]))})
    print(f"wrote {a.out}  ({wall:.0f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
