"""Unlabelled training samples: triplets of same-place crops from three frames of one rendered video.

Only the images are read (synthsurg.surgt.loader.iter_video with with_gt=False): rectified left views,
decoded one video at a time, from which random square regions are cut at the same place in frames
t, t+a, t+a+b. No ground truth file (gt_*.yaml, gt_exact csv, tracks.npz, dense.npz) is opened, so a
dataset with them deleted trains the same. The pool is a fixed uint8 tensor: memory is
n_videos * per_video * 3 crops, about 21 KB a triplet at 48 px.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2 as cv
import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.surgt import read_config
from synthsurg.surgt.loader import iter_video


@dataclass(frozen=True)
class PoolConfig:
    """How triplets are drawn from each video."""

    crop_px: int = 48  # network input side
    per_video: int = 16  # triplets per video
    max_gap_frames: int = 4  # each of the two steps t -> t+a -> t+a+b is 1..this many frames
    region_min_px: float = 24.0  # side of the image region a crop covers, drawn uniformly in [min, max]
    region_max_px: float = 72.0


def crop_square(image: np.ndarray, centre_xy: tuple[float, float], side_px: float, out_px: int) -> np.ndarray:
    """The square of `side_px` image pixels centred on `centre_xy`, resampled to out_px x out_px (bilinear;
    borders replicated). Output pixel j covers image x = cx + (j - (out_px - 1) / 2) * side_px / out_px."""
    s = side_px / out_px
    cx, cy = centre_xy
    m = np.array([[s, 0.0, cx - s * (out_px - 1) / 2], [0.0, s, cy - s * (out_px - 1) / 2]], np.float64)
    return cv.warpAffine(image, m, (out_px, out_px), flags=cv.INTER_LINEAR | cv.WARP_INVERSE_MAP,
                         borderMode=cv.BORDER_REPLICATE)


def dataset_videos(dataset: Path, max_videos: int | None = None) -> list[Path]:
    """Video folders of a SurgT-format dataset (every subset), in config order; the first max_videos.
    A video folder itself (one with info.yaml) is a one-video dataset."""
    dataset = Path(dataset)
    if (dataset / "info.yaml").is_file():
        return [dataset]
    config = dataset / "config.yaml" if dataset.is_dir() else dataset
    if not config.is_file():
        raise InputError(f"{config}: file not found (expected a dataset folder with config.yaml)")
    videos = [v.path for s in read_config(config).subsets for v in s.videos]
    if not videos:
        raise InputError(f"{config}: no videos listed")
    if max_videos is not None:
        if max_videos > len(videos):
            raise InputError(f"{config}: asked for {max_videos} videos, the dataset has {len(videos)}")
        videos = videos[:max_videos]
    return videos


def video_triplets(folder: Path, rng: np.random.Generator, cfg: PoolConfig, max_frames: int | None = None) -> np.ndarray:
    """(per_video, 3, crop_px, crop_px, 3) uint8 RGB crops of one video, images only."""
    frames = []
    for s in iter_video(folder, with_gt=False):
        frames.append(s.left[..., ::-1])
        if max_frames is not None and len(frames) == max_frames:
            break
    n = len(frames)
    if n < 3:
        raise InputError(f"{folder}: {n} frames decoded, need at least 3")
    h, w = frames[0].shape[:2]
    gap = max(1, min(cfg.max_gap_frames, (n - 1) // 2))
    out = np.empty((cfg.per_video, 3, cfg.crop_px, cfg.crop_px, 3), np.uint8)
    for k in range(cfg.per_video):
        a, b = rng.integers(1, gap + 1, size=2)
        t0 = int(rng.integers(0, n - a - b))
        side = float(rng.uniform(cfg.region_min_px, min(cfg.region_max_px, 0.9 * min(h, w))))
        cx = float(rng.uniform(side / 2, w - side / 2))
        cy = float(rng.uniform(side / 2, h - side / 2))
        for j, t in enumerate((t0, t0 + a, t0 + a + b)):
            out[k, j] = crop_square(frames[t], (cx, cy), side, cfg.crop_px)
    return out


def build_pool(videos: list[Path], seed: int, cfg: PoolConfig = PoolConfig(),
               max_frames: int | None = None) -> np.ndarray:
    """(n_videos * per_video, 3, 3, crop_px, crop_px) uint8 (triplet, frame, RGB channel, y, x)."""
    rng = np.random.default_rng(seed)
    pool = np.concatenate([video_triplets(v, rng, cfg, max_frames) for v in videos])
    return np.ascontiguousarray(pool.transpose(0, 1, 4, 2, 3))
