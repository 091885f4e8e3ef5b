"""What CoTracker's Kubric loader reads: `<seq>/frames/*.png` and `<seq>/<seq>.npy`.

Read from: facebookresearch/co-tracker, cotracker/datasets/kubric_movif_dataset.py, `KubricMovifDataset`:
`__init__` takes every folder of the root as a sequence; `getitem_helper` reads `sorted(os.listdir(
<seq>/frames))` with imageio (RGB), then `np.load(<seq>/<seq>.npy, allow_pickle=True).item()` and uses the
keys "coords" [N, T, 2] and "visibility" [N, T] only, transposing both to time-major and applying
`np.logical_not` to "visibility". The stored "visibility" is therefore an occlusion flag: CoTracker's
conversion from Kubric (co-tracker issue #8) stores Kubric's `occluded` under that key. The coordinates
are Kubric's `target_points` (google-research/kubric, challenges/point_tracking/dataset.py): raster pixels,
pixel i's centre at i + 0.5.

  <seq>/frames/000.png ...  the rectified left view, RGB PNG, zero-padded to at least 3 digits (so that
                            the loader's lexicographic sort is frame order; CoTracker3_Kubric names them
                            000.png ... 119.png)
  <seq>/<seq>.npy           a pickled dict {"coords": float32 [N, T, 2] (x, y) raster pixels of the
                            written frames (x_opencv + 0.5, scaled by S / W with --resize S),
                            "visibility": bool [N, T] TRUE WHERE OCCLUDED (tracks.npz's occluded_left)}

Left out: the depth maps and the other keys of the CoTracker3_Kubric release ("coords_depth", "depth",
camera; co-tracker issue #152), which this loader does not read.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cv2 as cv
import numpy as np

from synthsurg.points.exports import RASTER_OFFSET_PX, ExportVideo


COTRACKER_SEQUENCE_LEN = 24
COTRACKER_TRAJ_PER_SAMPLE = 768
"""KubricMovifDataset's defaults (sequence_len, traj_per_sample)."""


def cotracker_shortfall(video: ExportVideo, seq_len: int = COTRACKER_SEQUENCE_LEN,
                        traj_per_sample: int = COTRACKER_TRAJ_PER_SAMPLE) -> str | None:
    """Why CoTracker's loader would fail on this video at its defaults, with the numbers; None if it does not.

    The loader (getitem_helper) asserts seq_len <= frames, draws a clip start with
    np.random.choice(frames - seq_len) (0 where they are equal), and samples traj_per_sample tracks among
    those visible on the clip's frame 0 plus those visible on its frame seq_len // 2 (one list, a track
    visible on both counted twice); with fewer, the sample is marked failed and replaced by zeros. The
    counts here are before its 384x512 crop, which only lowers them where the frames are larger."""
    t = video.n_frames
    if t < seq_len:
        return (f"{video.name}: {t} frames, fewer than CoTracker's sequence_len {seq_len}: its Kubric loader "
                f"fails on every sample (generate more --frames, or train with a shorter sequence_len)")
    visible = (~video.tracks["occluded_left"].astype(bool)).sum(axis=0)
    starts = np.arange(max(1, t - seq_len))
    counts = visible[starts] + visible[starts + seq_len // 2]
    short = int((counts < traj_per_sample).sum())
    if not short:
        return None
    return (f"{video.name}: {short} of {len(starts)} clip starts give fewer than CoTracker's traj_per_sample "
            f"{traj_per_sample} tracks visible on the clip's frames 0 and {seq_len // 2} (as few as {counts.min()}): "
            f"its Kubric loader replaces those samples with zeros (generate more --tracks, or train with a smaller "
            f"traj_per_sample)")


def frame_name(index: int, n_frames: int) -> str:
    return f"{index:0{max(3, len(str(n_frames - 1)))}d}.png"


def kubric_annotations(video: ExportVideo, size: int | None) -> dict[str, np.ndarray]:
    scale = np.ones(2) if size is None else np.array([size / video.width_px, size / video.height_px])
    coords = (video.tracks["points_left"].astype(np.float64) + RASTER_OFFSET_PX) * scale
    # the loader computes visible = logical_not(annotations["visibility"]): store the occlusion flag
    return {"coords": coords.astype(np.float32), "visibility": video.tracks["occluded_left"].astype(bool)}


def write_kubric(videos: Iterable[ExportVideo], folder: Path, size: int | None = None) -> None:
    """One `<name>/` per video inside `folder` (an existing, empty folder the caller renames when done)."""
    for video in videos:
        seq = Path(folder) / video.name
        (seq / "frames").mkdir(parents=True)
        for f, (left, _right) in enumerate(video.frames()):
            if size is not None and (video.width_px, video.height_px) != (size, size):
                left = cv.resize(left, (size, size), interpolation=cv.INTER_AREA)
            if not cv.imwrite(str(seq / "frames" / frame_name(f, video.n_frames)), left):  # BGR in, RGB PNG
                raise OSError(f"{seq / 'frames'}: cannot write frame {f}")
        np.save(seq / f"{video.name}.npy", np.array(kubric_annotations(video, size), dtype=object),
                allow_pickle=True)
