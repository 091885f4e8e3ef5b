"""Export a SurgT-format dataset's videos with their exact point tracks (tracks.npz) to the formats of
point-tracking projects: `python -m synthsurg export DATASET --format tapvid|kubric|tapvid3d|stir --out PATH`.

This module reads (config.yaml, info.yaml, calibration.yaml, tracks.npz, the stacked video, with the base
layer's readers, decoding and rectifying as the SurgT tool does); the writers in synthsurg.points.exports
write. The views written are the rectified ones, which tracks.npz's points live in: TAP-Vid, Kubric and
TAPVid-3D have no calibration to undo a distortion with, and STIR's loader handles only a rectified pair
(its calib.json is written, as the rectified pair's calibration). Layouts and conventions: the docstrings
of synthsurg.points.exports.{tapvid, kubric, tapvid3d, stir}.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from synthsurg.errors import InputError
from synthsurg.files import atomic_folder, replacing
from synthsurg.format.rectify import Rectifier
from synthsurg.format.surgt import read_calibration, read_config, read_info
from synthsurg.format.tracks import read_tracks
from synthsurg.format.video import stereo_frames
from synthsurg.points.exports import ExportVideo
from synthsurg.points.exports.kubric import cotracker_shortfall, write_kubric
from synthsurg.points.exports.stir import write_stir
from synthsurg.points.exports.tapvid import write_tapvid
from synthsurg.points.exports.tapvid3d import write_tapvid3d

FORMATS = ("tapvid", "kubric", "tapvid3d", "stir")
RESIZABLE = ("tapvid", "kubric")


def _fps(path: Path) -> float:
    import cv2 as cv

    cap = cv.VideoCapture(str(path))
    try:
        fps = cap.get(cv.CAP_PROP_FPS) if cap.isOpened() else 0.0
    finally:
        cap.release()
    if not (fps > 0 and np.isfinite(fps)):
        raise InputError(f"{path}: cannot read the frame rate")
    return float(fps)


def _frames(video_path: Path, stack: str, width: int, height: int, rect: Rectifier,
            n_frames: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    n = 0
    for views in stereo_frames(video_path, stack, width, height, rect):
        if n == n_frames:
            raise InputError(f"{video_path}: more than the {n_frames} frames of tracks.npz")
        yield views
        n += 1
    if n != n_frames:
        raise InputError(f"{video_path}: {n} frames decoded, tracks.npz has {n_frames}")


def load_videos(dataset: Path, subset: str | None = None) -> list[ExportVideo]:
    """The videos of the dataset (folder or its config.yaml) that `points` scores: those of `subset`, or
    of every subset with is_to_evaluate; named `<case>_<video>` (points' `CASE/VIDEO`). Their tracks are
    read and checked; frames are decoded later, when a writer iterates them. A video without tracks.npz is
    refused."""
    dataset = Path(dataset)
    config = read_config(dataset / "config.yaml" if dataset.is_dir() else dataset)
    videos: list[ExportVideo] = []
    for s in config.selected(subset):
        for v in s.videos:
            if not (v.path / "tracks.npz").is_file():
                raise InputError(f"{v.path}: no tracks.npz; export needs point tracks (make the dataset with "
                                 f"`generate --tracks N`)")
            info = read_info(v.path / "info.yaml")
            calib = read_calibration(v.path / "calibration.yaml")
            tracks = read_tracks(v.path)
            n_frames = tracks["points_left"].shape[1]
            rect = Rectifier.from_calibration(calib, info.width_px, info.height_px)
            video_path = v.path / info.name_video
            if not video_path.is_file():
                raise InputError(f"{video_path}: file not found")

            def frames(video_path=video_path, info=info, rect=rect, n_frames=n_frames):
                return _frames(video_path, info.video_stack, info.width_px, info.height_px, rect, n_frames)

            videos.append(ExportVideo(f"{v.case}_{v.video}", info.width_px, info.height_px,
                                      _fps(video_path), rect.rect.p1, rect.rect.p2, tracks, frames))
    names = [v.name for v in videos]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise InputError(f"{config.path}: two videos would both be exported as {twice!r} (a video id in more than "
                         f"one subset: choose one with --subset)")
    if not videos:
        raise InputError(f"{config.path}: no videos to export")
    return videos


def export(dataset: Path, fmt: str, out: Path, resize: int | None = None, subset: str | None = None,
           warn: Callable[[str], None] | None = None) -> list[str]:
    """Write the dataset's videos (load_videos) in format `fmt` at `out` (a file for tapvid, a folder
    otherwise), which must not exist; it appears complete or not at all. Returns the names of the videos
    written. kubric: `warn` gets a line per video that CoTracker's loader would fail on at its defaults."""
    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}; known: {', '.join(FORMATS)}")
    if resize is not None and fmt not in RESIZABLE:
        raise InputError(f"--resize applies to {' and '.join(RESIZABLE)} only: tapvid3d keeps the native size "
                         f"(its evaluator rescales the intrinsics), stir is 1280x1024 (what STIRLoader reads)")
    if resize is not None and resize < 2:
        raise InputError(f"--resize must be at least 2 px, got {resize}")
    out = Path(out)
    if out.exists() or out.is_symlink():
        raise InputError(f"{out}: already exists; export writes a new {'file' if fmt == 'tapvid' else 'folder'}")
    videos = load_videos(dataset, subset)
    if fmt == "kubric" and warn is not None:
        for line in filter(None, map(cotracker_shortfall, videos)):
            warn(line)
    if fmt == "tapvid":
        out.parent.mkdir(parents=True, exist_ok=True)
        with replacing(out) as tmp:
            write_tapvid(videos, tmp, resize)
    else:
        with atomic_folder(out) as tmp:
            if fmt == "kubric":
                write_kubric(videos, tmp, resize)
            elif fmt == "tapvid3d":
                write_tapvid3d(videos, tmp)
            else:
                write_stir(videos, tmp, out.resolve())
    return [v.name for v in videos]
