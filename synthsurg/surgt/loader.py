"""Training-data access: (left, right, ground truth) frames or clips of a SurgT-format dataset, with
the rectification applied (the frame the GT boxes live in). Memory is bounded by the clip length."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synthsurg.surgt.format import GTFrame, read_config
from synthsurg.surgt.protocol import load_video
from synthsurg.surgt.rectify import Rectifier
from synthsurg.video import read_frames, split_stereo


@dataclass(frozen=True, eq=False)
class StereoSample:
    frame: int
    left: np.ndarray  # BGR uint8 (H, W, 3), rectified
    right: np.ndarray
    gt: tuple[GTFrame, ...]  # per keypoint


def iter_video(path: Path, rectify: bool = True, start: int = 0) -> Iterator[StereoSample]:
    """Every frame of one video folder from `start` on (decoding from the first frame: H.264 seeks
    are not exact)."""
    data = load_video(path)
    info = data.info
    rect = Rectifier.from_calibration(data.calib, info.width_px, info.height_px) if rectify else None
    for f, frame in enumerate(read_frames(data.video_path)):
        if f < start:
            continue
        views = split_stereo(frame, info.video_stack, info.width_px, info.height_px)
        left, right = rect(*views) if rect else (views[0].copy(), views[1].copy())
        yield StereoSample(f, left, right, tuple(g[f] for g in data.gt))


def iter_clips(path: Path, length: int, stride: int = 1, rectify: bool = True) -> Iterator[list[StereoSample]]:
    """Sliding windows of `length` consecutive frames, a new one every `stride` frames."""
    window: deque[StereoSample] = deque(maxlen=length)
    for s in iter_video(path, rectify):
        window.append(s)
        if len(window) == length and (s.frame - (length - 1)) % stride == 0:
            yield list(window)


@dataclass(frozen=True)
class ClipIndex:
    """Random access to clips over a dataset: item i is (video folder, first frame); for a Dataset class."""

    items: tuple[tuple[Path, int], ...]
    length: int

    @classmethod
    def build(cls, dataset: Path, length: int, stride: int, subset: str | None = None) -> "ClipIndex":
        config = read_config(Path(dataset) / "config.yaml" if Path(dataset).is_dir() else Path(dataset))
        items = []
        for s in config.subsets:
            if subset is not None and s.name != subset:
                continue
            for v in s.videos:
                n = len(load_video(v.path).gt[0])
                items += [(v.path, f) for f in range(0, n - length + 1, stride)]
        return cls(tuple(items), length)

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> list[StereoSample]:
        path, start = self.items[i]
        clip = []
        for s in iter_video(path, start=start):
            clip.append(s)
            if len(clip) == self.length:
                break
        return clip
