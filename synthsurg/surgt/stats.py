"""The SurgT paper's case-description statistics, for any SurgT-format dataset (ours or the real one).

Per keypoint of a video, over its ground truth (boxes in rectified pixels, 3D from Q):
  vel_2d_px_per_frame  mean image speed of the left box centre between consecutive labelled frames
  vel_3d_mm_per_frame  mean speed of the triangulated box centre between consecutive labelled frames
  distance_range_mm    max - min of the camera-to-keypoint distance over the labelled frames
  ignore_pct           share of frames that are difficult or not visible in both views
  discontinuities      number of runs of one or more consecutive ignore frames
  ncc                  mean normalised cross-correlation of each anchor's left box template against the
                       later labelled boxes of that anchor's sub-sequence (resized to the template), on grey
                       levels, zero-mean (OpenCV TM_CCOEFF_NORMED: Pearson correlation of the two patches)
  ncc_ccorr            the same pairs, non-zero-mean (TM_CCORR_NORMED: sum(T I) / sqrt(sum T^2 sum I^2), the
                       cosine of the raw grey levels: about (m^2 + r s^2) / (m^2 + s^2) for mean m, std s and
                       correlation r, so near 1 wherever the contrast s/m is small; it moves little when the
                       appearance changes - ncc stays our signal of that)
"Labelled" = visible and not difficult. A video's value is the mean over its keypoints, a case's the
mean over its videos (the paper reports per-case averages).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Sequence

import cv2 as cv
import numpy as np

from synthsurg.format.surgt import GTFrame, Subset
from synthsurg.surgt.metrics import box_centre
from synthsurg.format.rules import terminator_frame
from synthsurg.surgt.protocol import load_video
from synthsurg.format.rectify import Rectifier
from synthsurg.format.video import read_frames, split_stereo


@dataclass(frozen=True)
class CaseStats:
    vel_2d_px_per_frame: float
    vel_3d_mm_per_frame: float
    distance_range_mm: float
    ignore_pct: float
    discontinuities: float
    ncc: float
    ncc_ccorr: float


def labelled(g: GTFrame) -> bool:
    return g.visible and not g.difficult and g.box_left is not None and g.box_right is not None


def centres_3d(gt: Sequence[GTFrame], q: np.ndarray) -> np.ndarray:
    """(n, 3) triangulated box centres, NaN where not labelled or the disparity is not positive."""
    out = np.full((len(gt), 3), np.nan)
    for i, g in enumerate(gt):
        if labelled(g):
            cl, cr = box_centre(g.box_left), box_centre(g.box_right)
            d = cl[0] - cr[0]
            if d > 0:
                h = q @ np.array([cl[0], cl[1], d, 1.0])
                out[i] = h[:3] / h[3]
    return out


def ignore_runs(gt: Sequence[GTFrame]) -> int:
    ignore = [not labelled(g) for g in gt]
    return sum(1 for i, x in enumerate(ignore) if x and (i == 0 or not ignore[i - 1]))


def geometry_stats(gt: Sequence[GTFrame], q: np.ndarray) -> dict:
    c2 = np.array([box_centre(g.box_left) if labelled(g) else (np.nan, np.nan) for g in gt])
    c3 = centres_3d(gt, q)
    v2 = np.linalg.norm(np.diff(c2, axis=0), axis=1)
    v3 = np.linalg.norm(np.diff(c3, axis=0), axis=1)
    dist = np.linalg.norm(c3, axis=1)
    dist = dist[np.isfinite(dist)]
    n_ignore = sum(not labelled(g) for g in gt)
    return {
        "vel_2d_px_per_frame": float(np.nanmean(v2)) if np.isfinite(v2).any() else np.nan,
        "vel_3d_mm_per_frame": float(np.nanmean(v3)) if np.isfinite(v3).any() else np.nan,
        "distance_range_mm": float(dist.max() - dist.min()) if len(dist) else np.nan,
        "ignore_pct": 100.0 * n_ignore / len(gt),
        "discontinuities": float(ignore_runs(gt)),
    }


def _patch(im: np.ndarray, box) -> np.ndarray | None:
    u, v, w, h = (int(round(x)) for x in box)
    if u < 0 or v < 0 or w < 2 or h < 2 or u + w > im.shape[1] or v + h > im.shape[0]:
        return None
    return cv.cvtColor(im[v:v + h, u:u + w], cv.COLOR_BGR2GRAY)


def template_scores(patch: np.ndarray, tpl: np.ndarray) -> tuple[float, float]:
    """(zero-mean TM_CCOEFF_NORMED, non-zero-mean TM_CCORR_NORMED) of a patch the template's size."""
    return (float(cv.matchTemplate(patch, tpl, cv.TM_CCOEFF_NORMED)[0, 0]),
            float(cv.matchTemplate(patch, tpl, cv.TM_CCORR_NORMED)[0, 0]))


def ncc_from_frames(frames_left: dict[int, np.ndarray], gt: Sequence[GTFrame], anchors: Sequence[int]) -> dict:
    """{"ncc", "ncc_ccorr"}: mean of each of the two scores of the anchor templates against the later
    labelled boxes up to the terminator frame (the same pairs for both)."""
    end = terminator_frame(gt)
    scores = []
    for a in anchors:
        if a not in frames_left or not labelled(gt[a]):
            continue
        tpl = _patch(frames_left[a], gt[a].box_left)
        if tpl is None or tpl.std() == 0:
            continue
        for f in range(a + 1, end + 1):
            if f in frames_left and labelled(gt[f]):
                p = _patch(frames_left[f], gt[f].box_left)
                if p is not None:
                    p = cv.resize(p, (tpl.shape[1], tpl.shape[0]), interpolation=cv.INTER_LINEAR)
                    scores.append(template_scores(p, tpl))
    m = np.mean(scores, axis=0) if scores else (np.nan, np.nan)
    return {"ncc": float(m[0]), "ncc_ccorr": float(m[1])}


def video_stats(path, anchors: Sequence[Sequence[int]], is_to_rectify: bool = True) -> CaseStats:
    """Statistics of one video folder (anchors per keypoint, as in the dataset config)."""
    data = load_video(path)
    info = data.info
    rect = Rectifier.from_calibration(data.calib, info.width_px, info.height_px)
    # NCC needs the rectified left view at labelled frames from the first anchor on: one decode
    first = min((a for kp in anchors for a in kp), default=len(data.gt[0]))
    wanted = {f for gt in data.gt for f, g in enumerate(gt) if f >= first and labelled(g)}
    frames = {}
    for f, frame in enumerate(read_frames(data.video_path)):
        if f in wanted:
            left, right = split_stereo(frame, info.video_stack, info.width_px, info.height_px)
            frames[f] = rect(left, right)[0] if is_to_rectify else left
    per_kp = []
    for gt, kp_anchors in zip(data.gt, anchors):
        s = geometry_stats(gt, rect.rect.q)
        s.update(ncc_from_frames(frames, gt, kp_anchors))
        per_kp.append(s)
    return CaseStats(**{f.name: float(np.nanmean([s[f.name] for s in per_kp])) for f in fields(CaseStats)})


def mean_stats(parts: Sequence[CaseStats]) -> CaseStats:
    return CaseStats(**{f.name: float(np.nanmean([getattr(p, f.name) for p in parts])) for f in fields(CaseStats)})


def subset_stats(subset: Subset, is_to_rectify: bool = True) -> dict[str, CaseStats]:
    """{case: stats averaged over its videos}, plus "overall" (the mean over the cases)."""
    per_case = {}
    for case in subset.cases():
        per_case[case] = mean_stats([video_stats(v.path, v.anchors, is_to_rectify) for v in subset.videos
                                     if v.case == case])
    per_case["overall"] = mean_stats(list(per_case.values()))
    return per_case


def stats_table(name: str, per_case: dict[str, CaseStats]) -> str:
    head = (f"{'':<12}{'vel 2D [px/f]':>14}{'vel 3D [mm/f]':>14}{'dist range [mm]':>16}{'ignore %':>10}"
            f"{'discont.':>10}{'NCC':>7}{'NCC ccorr':>10}")
    rows = [name.upper(), head]
    for case, s in per_case.items():
        rows.append(f"{case:<12}{s.vel_2d_px_per_frame:>14.2f}{s.vel_3d_mm_per_frame:>14.2f}{s.distance_range_mm:>16.1f}"
                    f"{s.ignore_pct:>10.1f}{s.discontinuities:>10.1f}{s.ncc:>7.2f}{s.ncc_ccorr:>10.3f}")
    return "\n".join(rows)
