"""Two proxies on a real stereo clip (no real point ground truth exists offline); never tuned on.

  warp   the clip's first rectified left frame under a smooth known warp that grows over WARP_FRAMES
         frames (a sinusoidal deformation plus a drift); grid points are tracked from the undeformed
         frame and scored by TAP-Vid <delta_avg (all points visible, at 256x256).
  lr     left -> right on every rectified pair: grid points of the left view tracked into the right view
         as a two-frame sequence; in rectified views a point keeps its row, so the vertical offset |dy|
         is the error (0 is the truth). Median |dy| and the share below 1 px are reported.
The clip is rectified with synthsurg.format.rectify and downscaled to WIDTH_PX wide.
"""

from __future__ import annotations

from pathlib import Path

import cv2 as cv
import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.rectify import Rectifier
from synthsurg.format.surgt import read_calibration
from synthsurg.format.video import read_frames, split_stereo
from synthsurg.points import score as ps

WIDTH_PX = 320
WARP_FRAMES = 24
LR_RADIUS_CELLS = 12  # the head's window for left -> right: disparities reach ~40 px at this width


def rectified_pairs(folder: Path, width_px: int = WIDTH_PX) -> list[tuple[np.ndarray, np.ndarray]]:
    folder = Path(folder)
    calib = read_calibration(folder / "calibration.yaml")
    frames = list(read_frames(folder / "video.mp4"))
    if not frames:
        raise InputError(f"{folder / 'video.mp4'}: no frames")
    h, w2 = frames[0].shape[:2]
    rect = Rectifier.from_calibration(calib, w2 // 2, h)
    s = width_px / (w2 // 2)
    size = (width_px, int(round(h * s / 4)) * 4)
    return [tuple(cv.resize(v, size, interpolation=cv.INTER_AREA) for v in rect(*split_stereo(f, "horizontal", w2 // 2, h)))
            for f in frames]


def warp_sequence(base: np.ndarray, query_xy: np.ndarray, n_frames: int = WARP_FRAMES):
    """(frames [n of H x W x 3], GT tracks [N, n, 2]): frame t samples base at y + D_t(y); a base point p is
    at y_t with y_t + D_t(y_t) = p (fixed-point iteration; D is smooth and small)."""
    h, w = base.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)

    def disp(t, x, y):
        a = 6.0 * t / (n_frames - 1)
        return (a * np.sin(2 * np.pi * y / 90 + 0.3) + 0.5 * t, a * np.sin(2 * np.pi * x / 110 + 1.1) + 0.25 * t)

    frames, tracks = [], []
    for t in range(n_frames):
        dx, dy = disp(t, xs, ys)
        frames.append(cv.remap(base, xs + dx.astype(np.float32), ys + dy.astype(np.float32), cv.INTER_LINEAR,
                               borderMode=cv.BORDER_REFLECT))
        y = query_xy.astype(np.float64).copy()
        for _ in range(30):
            ddx, ddy = disp(t, y[:, 0], y[:, 1])
            y = query_xy - np.stack([ddx, ddy], axis=-1)
        tracks.append(y)
    return frames, np.stack(tracks, 1)


def grid_points(h: int, w: int, step: int = 16, margin: int = 32) -> np.ndarray:
    ys, xs = np.mgrid[margin:h - margin:step, margin:w - margin:step]
    return np.stack([xs.ravel(), ys.ravel()], -1).astype(np.float64)


def _run_lk(frames, q):
    from synthsurg.trackers.points import LKPointTracker

    tr = LKPointTracker(frames[0], frames[0], q)
    pts = [q] + [tr.update(f, f)[0] for f in frames[1:]]
    return np.stack(pts, 1)


def _run_head(net, head, frames, q):
    import torch

    from examples.pretrain.model import encode_frames, track_clip

    with torch.no_grad():
        feats = encode_frames(net, np.stack([cv.cvtColor(f, cv.COLOR_BGR2RGB) for f in frames]))
    pos, _ = track_clip(feats, q, np.zeros(len(q), np.int64), head)
    return pos.astype(np.float64)


def run_proxies(folder: Path, checkpoints: dict[str, Path], n_pairs: int = 10, warp_frames: int = WARP_FRAMES) -> dict:
    """{tracker: {warp_delta_avg, lr_dy_median_px, lr_dy_within_1px}} for LK, identity features and each
    checkpoint (its tuned head; the left->right window widened to LR_RADIUS_CELLS)."""
    from dataclasses import replace

    from examples.pretrain.model import HeadConfig, IdentityFeatures, load_checkpoint

    pairs = rectified_pairs(folder)[:n_pairs]
    h, w = pairs[0][0].shape[:2]
    q = grid_points(h, w)
    frames, gt = warp_sequence(pairs[0][0], q, warp_frames)
    runners = {"points-lk": _run_lk}
    nets = {"identity features": (IdentityFeatures(), HeadConfig(0.05, 5))}
    for arm, path in checkpoints.items():
        net, head, _ = load_checkpoint(path)
        nets[arm] = (net, head)
    for name, (net, head) in nets.items():
        runners[name] = (lambda n, hd: lambda fr, qq, lr=False: _run_head(
            n, replace(hd, radius_cells=LR_RADIUS_CELLS) if lr else hd, fr, qq))(net, head)
    out: dict = {"clip": Path(folder).name, "width_px": w, "height_px": h, "warp_frames": warp_frames,
                 "n_points": len(q), "n_pairs": len(pairs)}
    for name, run in runners.items():
        pred = run(frames, q)
        s = ps.score_video({"points_left": gt.astype(np.float32), "occluded_left": np.zeros(gt.shape[:2], bool)},
                           {"points_left": pred, "occluded_left": np.zeros(gt.shape[:2], bool)}, "first",
                           native_wh_px=(w, h))
        dys = []
        for left, right in pairs:
            lr = run([left, right], q, True) if name != "points-lk" else run([left, right], q)
            dys.append(np.abs(lr[:, 1, 1] - q[:, 1]))
        dy = np.concatenate(dys)
        out[name] = {"warp_delta_avg": float(s.metrics["delta_avg"]), "lr_dy_median_px": float(np.median(dy)),
                     "lr_dy_within_1px": float(np.mean(dy < 1.0))}
    return out
