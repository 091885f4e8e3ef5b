"""Stereo video I/O: H.264 writing with PyAV (libx264), reading with OpenCV as the SurgT tool does.

Reading goes through cv.VideoCapture so that the decoded pixels are the ones the reference
benchmarking tool feeds its trackers.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from synthsurg.errors import InputError


def split_stereo(frame: np.ndarray, stack: str, width_px: int, height_px: int) -> tuple[np.ndarray, np.ndarray]:
    """One stacked frame -> (left, right) views, as the reference splits it."""
    if stack == "vertical":
        return frame[:height_px, :], frame[height_px:, :]
    return frame[:, :width_px], frame[:, width_px:]


def stack_stereo(left: np.ndarray, right: np.ndarray, stack: str) -> np.ndarray:
    return np.concatenate([left, right], axis=0 if stack == "vertical" else 1)


def read_frames(path: Path) -> Iterator[np.ndarray]:
    """Decoded BGR frames of a video file, in order."""
    import cv2 as cv

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty")
    cap = cv.VideoCapture(str(path))
    if not cap.isOpened():
        raise InputError(f"{path}: cannot open video")
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield frame
    finally:
        cap.release()


class StereoVideoWriter:
    """Writes stacked stereo frames to an H.264 file frame by frame (memory does not grow)."""

    def __init__(self, path: Path, width_px: int, height_px: int, fps: float, crf: int = 18,
                 preset: str = "medium"):
        import av
        from fractions import Fraction

        if width_px % 2 or height_px % 2:
            raise InputError(f"H.264 (yuv420p) needs even frame sizes, got {width_px}x{height_px}")
        self._container = av.open(str(path), mode="w", format="mp4")
        self._stream = self._container.add_stream("libx264", rate=Fraction(fps).limit_denominator(1001))
        self._stream.width = width_px
        self._stream.height = height_px
        self._stream.pix_fmt = "yuv420p"
        # single-threaded x264 with fixed settings: the same frames give the same bytes
        self._stream.options = {"crf": str(crf), "preset": preset, "threads": "1"}
        self._av = av

    def write(self, frame_bgr: np.ndarray) -> None:
        frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(frame_bgr), format="bgr24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)

    def close(self) -> None:
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()

    def __enter__(self) -> "StereoVideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
