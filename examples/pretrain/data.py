"""Frames of a rendered data set, read two ways.

`video_folders` and `read_frames_left` open only config.yaml, each video's info.yaml, calibration.yaml and
video file: what the self-supervised arm sees (no ground truth; tests/examples/test_pretrain.py deletes
every GT file before it trains). `read_labelled` adds the video's tracks.npz, for the supervised arm and
for scoring.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2 as cv
import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.rectify import Rectifier
from synthsurg.format.surgt import read_calibration, read_config, read_info
from synthsurg.format.tracks import read_tracks
from synthsurg.format.video import stereo_frames


def video_folders(dataset: Path) -> list[tuple[str, Path]]:
    """(CASE/VIDEO, folder) of every video of a data set (its config.yaml), in order."""
    path = Path(dataset)
    config = read_config(path / "config.yaml" if path.is_dir() else path)
    out = [(f"{v.case}/{v.video}", v.path) for s in config.subsets for v in s.videos]
    if not out:
        raise InputError(f"{config.path}: no videos")
    return out


def read_frames_left(folder: Path) -> np.ndarray:
    """The rectified left view of a video as uint8 [T, H, W, 3] RGB (info.yaml, calibration.yaml and the
    video file only)."""
    folder = Path(folder)
    info = read_info(folder / "info.yaml")
    calib = read_calibration(folder / "calibration.yaml")
    rect = Rectifier.from_calibration(calib, info.width_px, info.height_px)
    frames = [cv.cvtColor(left, cv.COLOR_BGR2RGB)
              for left, _ in stereo_frames(folder / info.name_video, info.video_stack, info.width_px, info.height_px, rect)]
    if not frames:
        raise InputError(f"{folder / info.name_video}: no frames")
    return np.stack(frames)


@dataclass(frozen=True, eq=False)
class Labelled:
    name: str
    frames: np.ndarray  # uint8 [T, H, W, 3] RGB, rectified left view
    points: np.ndarray  # float32 [N, T, 2] rectified left pixels
    occluded: np.ndarray  # bool [N, T]
    tissue: np.ndarray  # bool [N]: the track lies on tissue (not on a tool)


def read_labelled(name: str, folder: Path) -> Labelled:
    tr = read_tracks(folder)
    frames = read_frames_left(folder)
    if tr["occluded_left"].shape[1] != len(frames):
        raise InputError(f"{Path(folder) / 'tracks.npz'}: {tr['occluded_left'].shape[1]} frames, the video has {len(frames)}")
    return Labelled(name, frames, tr["points_left"].astype(np.float32), tr["occluded_left"].astype(bool),
                    tr["shape"] == 0)
