"""Training-data access: (left, right, ground truth) frames or clips of a SurgT-format dataset, with
the rectification applied (the frame the GT boxes live in). Memory is bounded by the clip length.
clip_arrays stacks a clip (and its dense maps, where the video has dense.npz) for training code;
synthsurg.surgt.torch_data wraps it as a PyTorch Dataset."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synthsurg.format.surgt import GTFrame, read_calibration, read_config, read_info
from synthsurg.surgt.protocol import load_video
from synthsurg.format.rectify import Rectifier
from synthsurg.format.video import read_frames, split_stereo


@dataclass(frozen=True, eq=False)
class StereoSample:
    frame: int
    left: np.ndarray  # BGR uint8 (H, W, 3), rectified
    right: np.ndarray
    gt: tuple[GTFrame, ...]  # per keypoint
    folder: Path | None = None  # the video folder it came from


def iter_video(path: Path, rectify: bool = True, start: int = 0, with_gt: bool = True) -> Iterator[StereoSample]:
    """Every frame of one video folder from `start` on (decoding from the first frame: H.264 seeks
    are not exact). with_gt=False reads only info.yaml, calibration.yaml and the video (no ground-truth
    file need exist; each sample's gt is empty), for unsupervised training."""
    if with_gt:
        data = load_video(path)
        info, calib, video_path, gt = data.info, data.calib, data.video_path, data.gt
    else:
        info = read_info(Path(path) / "info.yaml")
        calib, video_path, gt = read_calibration(Path(path) / "calibration.yaml"), Path(path) / info.name_video, ()
    rect = Rectifier.from_calibration(calib, info.width_px, info.height_px) if rectify else None
    for f, frame in enumerate(read_frames(video_path)):
        if f < start:
            continue
        views = split_stereo(frame, info.video_stack, info.width_px, info.height_px)
        left, right = rect(*views) if rect else (views[0].copy(), views[1].copy())
        yield StereoSample(f, left, right, tuple(g[f] for g in gt), Path(path))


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


DENSE_FIELDS = ("depth_left", "depth_right", "shape_left", "shape_right", "flow_forward", "flow_backward")


def _boxes(gts: list[GTFrame | None], side: str) -> np.ndarray:
    return np.array([getattr(g, side) if g is not None and getattr(g, side) is not None else (np.nan,) * 4
                     for g in gts], np.float32)


def clip_arrays(clip: list[StereoSample], with_dense: bool = True) -> dict[str, np.ndarray]:
    """A clip as stacked arrays (T frames, K keypoints): left, right uint8 (T, H, W, 3) RGB, rectified;
    boxes_left, boxes_right float32 (T, K, 4) (x, y, w, h px; NaN where not visible); visible, difficult
    bool (T, K); frame int64 (T,). With with_dense and a dense.npz beside the video: the dense fields
    (see synthsurg.format.dense) stacked over the clip, e.g. flow_forward float32 (T, H, W, 2)."""
    out = {"frame": np.array([s.frame for s in clip], np.int64),
           "left": np.stack([s.left[..., ::-1] for s in clip]), "right": np.stack([s.right[..., ::-1] for s in clip]),
           "visible": np.array([[g.visible for g in s.gt] for s in clip], bool),
           "difficult": np.array([[g.difficult for g in s.gt] for s in clip], bool)}
    out["boxes_left"] = np.stack([_boxes(list(s.gt), "box_left") for s in clip])
    out["boxes_right"] = np.stack([_boxes(list(s.gt), "box_right") for s in clip])
    if with_dense and clip and clip[0].folder is not None and (clip[0].folder / "dense.npz").is_file():
        from synthsurg.format.dense import DenseReader

        with DenseReader(clip[0].folder) as dense:
            frames = [dense[s.frame] for s in clip]
        for name in DENSE_FIELDS:
            out[name] = np.stack([getattr(d, name) for d in frames])
    return out
