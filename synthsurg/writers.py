"""Writers, the last stage: sinks fed per frame (the video, the dense maps) and the truth files of one
video folder, all in the SurgT layout (synthsurg.format). Each sink closes its file and thread on error."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from synthsurg.files import NpzStream, atomic_write_text
from synthsurg.format import dense as dense_format
from synthsurg.format.events import events_json
from synthsurg.format.gt_exact import exact_csv
from synthsurg.format.surgt import Calibration, VideoInfo, gt_to_yaml, info_to_yaml, write_calibration
from synthsurg.format.tracks import write_tracks
from synthsurg.format.video import BackgroundWriter, StereoVideoWriter
from synthsurg.truth.video_truth import KeypointTruth

VIDEO_NAME = "video.mp4"


class VideoSink:
    """The stacked stereo video: `put(f, (left, right))` per frame, in order; `prepare` turns that into the
    stacked frame (the endoscope's image formation) on the encoder's thread."""

    def __init__(self, folder: Path, frame_w_px: int, frame_h_px: int, fps_hz: float, crf: int, preset: str,
                 prepare: Callable):
        writer = StereoVideoWriter(folder / VIDEO_NAME, frame_w_px, frame_h_px, fps_hz, crf=crf, preset=preset,
                                   channels="rgb")
        self._background = BackgroundWriter(writer, prepare)

    def put(self, f: int, pair: tuple[np.ndarray, np.ndarray]) -> None:
        self._background.put((f, pair))

    def __enter__(self) -> "VideoSink":
        return self

    def __exit__(self, *exc) -> None:
        self._background.__exit__(*exc)


class DenseSink:
    """dense.npz, one frame's maps at a time (deflated on its own thread); the header is added on success."""

    def __init__(self, folder: Path, header: dict[str, np.ndarray]):
        self._background = BackgroundWriter(NpzStream(folder / "dense.npz"))
        self._header = header

    def put(self, f: int, arrays: dict[str, np.ndarray]) -> None:
        self._background.put(dense_format.frame_members(f, arrays))

    def __enter__(self) -> "DenseSink":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self._background.put(self._header)
        self._background.__exit__(exc_type, *exc)


def write_truth(folder: Path, video_id: str, keypoints: list[KeypointTruth], tracks: dict | None,
                calibration: Calibration, info: VideoInfo) -> None:
    """Per keypoint gt_rectified_K.yaml, gt_exact_K.csv and events_K.json; tracks.npz; calibration.yaml;
    info.yaml (names every gt file, written last)."""
    for k, (name, kp) in enumerate(zip(info.name_ground_truth, keypoints, strict=True)):
        atomic_write_text(folder / name, gt_to_yaml([kf.gt() for kf in kp.frames]))
        atomic_write_text(folder / f"gt_exact_{k}.csv", exact_csv(list(kp.frames), k, kp.point.face, kp.point.bary))
        atomic_write_text(folder / f"events_{k}.json", events_json(video_id, list(kp.anchors), kp.event_types))
    if tracks is not None:
        write_tracks(folder / "tracks.npz", tracks)
    write_calibration(folder / "calibration.yaml", calibration)
    atomic_write_text(folder / "info.yaml", info_to_yaml(info))
