"""What a video task writes beyond its frames, and how it renders: the options that travel together from
the command line through generate and the executors to stages.render_video."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VideoOutputs:
    n_keypoints: int = 1  # tracked keypoints (gt_rectified_K.yaml, gt_exact_K.csv) per video
    variant: str = "auto"  # Mitsuba variant: auto, llvm_ad_rgb, cuda_ad_rgb, scalar_rgb
    n_tracks: int = 0  # dense tissue point tracks (tracks.npz); 0: none
    with_dense: bool = False  # per-pixel depth, disparity, flow and tool masks (dense.npz)
