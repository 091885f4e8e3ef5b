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
        # bitexact: no creation time or muxer version in the header, so equal frames give equal files
        self._container = av.open(str(path), mode="w", format="mp4", options={"fflags": "+bitexact"})
        rate = Fraction(fps).limit_denominator(1001)
        self._stream = self._container.add_stream("libx264", rate=rate)
        self._stream.width = width_px
        self._stream.height = height_px
        self._stream.pix_fmt = "yuv420p"
        # the same frames must give the same bytes: one thread, and no lookahead or B-frames
        # (zerolatency), whose decisions were seen to change when other work ran between frames
        self._stream.options = {"crf": str(crf), "preset": preset, "tune": "zerolatency", "threads": "1"}
        self._av = av
        self._n = 0
        self._time_base = 1 / rate

    def write(self, frame_bgr: np.ndarray) -> None:
        frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(frame_bgr), format="bgr24")
        frame = frame.reformat(format="yuv420p", threads=1)  # threaded swscale was not reproducible
        frame.pts = self._n  # explicit timestamps (in frames): rate control must not see anything else
        frame.time_base = self._time_base
        self._n += 1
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
