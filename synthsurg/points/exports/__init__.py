"""Writers of point-tracking datasets in other projects' formats, one module per format.

The writers are reader-free: they get each video as an `ExportVideo` (rectified frames, tracks.npz's
arrays, the rectified projections) from `synthsurg.points.export`, which reads the dataset, and write
files only. Nothing here is copied from the projects named; each format is written anew from its
published description and the code that reads it (named in each module).

Pixel conventions. tracks.npz holds OpenCV pixel coordinates (pixel i's centre at i). TAP-Vid, Kubric
and TAPVid-3D use raster coordinates (google-deepmind/tapnet README.md, "A Note on Coordinates": (0, 0)
is the upper-left corner of the upper-left pixel, so pixel i's centre is at i + 0.5; kubric
challenges/point_tracking/dataset.py converts "from raster to pixel coordinates" with x - 0.5). So
x_raster = x_opencv + 0.5 in those three; STIR (OpenCV contour centres on integer pixels) keeps OpenCV.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

RASTER_OFFSET_PX = 0.5
"""x_raster = x_opencv + RASTER_OFFSET_PX (see the module docstring)."""


@dataclass(frozen=True, eq=False)
class ExportVideo:
    """One video of the dataset, as the writers need it.

    name: a unique file/folder name for the video (`<case>_<video>`, points' `CASE/VIDEO`).
    frames(): a fresh iterator of (left, right) BGR uint8 (H, W, 3) frames, rectified (the frames
        tracks.npz's points live in), in order; it checks the frame count against the tracks.
    tracks: tracks.npz's arrays (synthsurg.format.tracks.read_tracks).
    p1, p2: 3x4 rectified projections of the left and right views (synthsurg.format.rectify).
    """

    name: str
    width_px: int
    height_px: int
    fps_hz: float
    p1: np.ndarray
    p2: np.ndarray
    tracks: dict[str, np.ndarray]
    frames: Callable[[], Iterator[tuple[np.ndarray, np.ndarray]]]

    @property
    def n_frames(self) -> int:
        return int(self.tracks["points_left"].shape[1])


def points_3d_mm(video: ExportVideo) -> np.ndarray:
    """[N, T, 3] float64: each track point in the rectified left camera frame (x right, y down, z forward,
    mm), back-projected from points_left and depth_mm with the rectified P1: X = (u - cx) z / fx,
    Y = (v - cy) z / fy, Z = z (the frame gt_exact_K.csv's x/y/z_rect_mm live in)."""
    fx, fy, cx, cy = video.p1[0, 0], video.p1[1, 1], video.p1[0, 2], video.p1[1, 2]
    uv = video.tracks["points_left"].astype(np.float64)
    z = video.tracks["depth_mm"].astype(np.float64)
    return np.stack([(uv[..., 0] - cx) * z / fx, (uv[..., 1] - cy) * z / fy, z], axis=-1)
