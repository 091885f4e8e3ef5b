"""Overlay clips: a tracker's boxes (or points) over the ground truth, as a GIF.

Boxes: from a result file's per-anchor records (the boxes the tracker gave, its failure frames), the left
and right view side by side. Points: from `points --json`'s worst_video record (the predicted tracks of
some of its queries), the left view. Both read the dataset's video and GT as the evaluator reads them;
the tracker is not run again. A failure frame has a red border and a label, and is held on screen longer.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.rectify import Rectifier
from synthsurg.format.surgt import read_config
from synthsurg.format.video import stereo_frames
from synthsurg.points.score import iter_rectified, load_points_video
from synthsurg.surgt.protocol import load_video

GT_BGR = (60, 200, 60)
PRED_BGR = (230, 60, 230)
FAIL_BGR = (40, 40, 230)
WIDTH_PX = 560  # the pair side by side is scaled to this width (but at most 3 times up)
MAX_FRAMES = 120  # longer runs keep every k-th frame (and every marked one): a GIF stays a few MB
FRAME_MS, HOLD_MS = 40, 700
LOST_PX_256 = 16.0  # a point is lost once it is this far off at 256x256 (TAP-Vid's largest threshold: a miss at all)


@dataclass(frozen=True)
class Worst:
    """The video a tracker did worst on (lowest Rob 2D), and the anchor the clip shows."""

    subset: str
    case: str
    video: str
    keypoint: int
    anchor: dict  # the anchor's record in the result file
    rob_2d: float


def worst_video(subsets: dict[str, dict]) -> Worst | None:
    """The scored video with the lowest Rob 2D (then EAO); of its anchors, the first that failed in 2D, else
    the first initialised. None when no video has a Rob 2D."""
    best = None
    for subset, s in subsets.items():
        for case, c in s["cases"].items():
            for video, v in c["videos"].items():
                if v.get("rob_2d") is None:
                    continue
                key = (v["rob_2d"], v.get("eao") if v.get("eao") is not None else 2.0)
                if best is None or key < best[0]:
                    best = (key, subset, case, video, v)
    if best is None:
        return None
    (rob, _), subset, case, video, v = best
    anchors = [(k["keypoint"], a) for k in v.get("keypoints", []) for a in k["anchors"] if a.get("init_frame") is not None]
    if not anchors:
        return None
    keypoint, anchor = next(((k, a) for k, a in anchors if a.get("fail_2d_frame") is not None), anchors[0])
    return Worst(subset, case, video, keypoint, anchor, rob)


def _draw_box(img: np.ndarray, box, colour, scale: float) -> None:
    import cv2 as cv

    if box is None:
        return
    u, v, w, h = (float(x) * scale for x in box)
    corners = (int(round(u)), int(round(v))), (int(round(u + w)), int(round(v + h)))
    cv.rectangle(img, *corners, (0, 0, 0), 4)  # a dark rim: the box reads over any texture
    cv.rectangle(img, *corners, colour, 2)


def overlay_clip(dataset: Path, worst: Worst, out: Path, label: str) -> list[dict]:
    """Write the GIF of `worst`'s anchor to `out`; returns the marks drawn: [{frame, kind}] with kind
    "2D failure" or "3D failure"."""
    import cv2 as cv
    from PIL import Image

    dataset = Path(dataset)
    config = read_config(dataset / "config.yaml" if dataset.is_dir() else dataset)
    entry = next((v for s in config.subsets if s.name == worst.subset for v in s.videos
                  if (v.case, v.video) == (worst.case, worst.video)), None)
    if entry is None:
        raise InputError(f"{config.path}: no video {worst.subset}/{worst.case}/{worst.video}, which the result "
                         f"file scores: is --dataset the dataset it was evaluated on?")
    data = load_video(entry.path)
    info = data.info
    if worst.keypoint >= len(data.gt):
        raise InputError(f"{entry.path}: the result file has keypoint {worst.keypoint}, info.yaml names "
                         f"{len(data.gt)} gt file(s)")
    gt = data.gt[worst.keypoint]
    a = worst.anchor
    first, n = a["first_frame"], len(a["box_left"])
    marks: dict[int, list[str]] = {}  # frame -> the failures on it (2D and 3D may fail on the same frame)
    for k, name in (("fail_2d_frame", "2D failure"), ("fail_3d_frame", "3D failure")):
        if a[k] is not None:
            marks.setdefault(a[k], []).append(name)
    frames_wanted = range(a["init_frame"], first + n)
    step = max(1, -(-len(frames_wanted) // MAX_FRAMES))
    keep = {f for f in frames_wanted if (f - frames_wanted.start) % step == 0} | set(marks)
    rect = Rectifier.from_calibration(data.calib, info.width_px, info.height_px) if config.is_to_rectify else None
    scale = min(3.0, WIDTH_PX / (2 * info.width_px))
    images, durations = [], []
    for f, (left, right) in enumerate(stereo_frames(data.video_path, info.video_stack, info.width_px, info.height_px,
                                                    rect)):
        if f >= frames_wanted.stop:
            break
        if f not in keep:
            continue
        if f >= len(gt):
            raise InputError(f"{entry.path / info.name_ground_truth[worst.keypoint]}: ground truth has {len(gt)} "
                             f"frames, the video more (frame {f})")
        views = []
        j = f - first
        for img, gt_box, key in ((left, gt[f].box_left, "box_left"), (right, gt[f].box_right, "box_right")):
            img = cv.resize(img, (round(info.width_px * scale), round(info.height_px * scale)),
                            interpolation=cv.INTER_AREA if scale < 1 else cv.INTER_NEAREST)
            _draw_box(img, gt_box, GT_BGR, scale)
            if 0 <= j < n:
                _draw_box(img, a[key][j], PRED_BGR, scale)
            views.append(img)
        pair = np.concatenate(views, axis=1)
        text = f"{label}  frame {f}" + ("  init" if f == a["init_frame"] else "")
        if f in marks:
            text += "  " + " + ".join(marks[f]).upper()
        _label(pair, text, f in marks)
        images.append(Image.fromarray(pair[..., ::-1]))
        durations.append(HOLD_MS if f in marks else FRAME_MS * step)
    if not images:
        raise InputError(f"{data.video_path}: no frame from {frames_wanted.start} on")
    _save_gif(images, durations, out)
    return [{"frame": f, "kind": k} for f, kinds in sorted(marks.items()) for k in kinds]


def _save_gif(images: list, durations: list[int], out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0,
                   optimize=False)
    tmp.replace(out)


def _label(pair: np.ndarray, text: str, failed: bool) -> None:
    import cv2 as cv

    if failed:
        cv.rectangle(pair, (0, 0), (pair.shape[1] - 1, pair.shape[0] - 1), FAIL_BGR, 8)
    cv.putText(pair, text, (6, 14), cv.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 3, cv.LINE_AA)
    cv.putText(pair, text, (6, 14), cv.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv.LINE_AA)


def lost_frames(record: dict, gt_points: np.ndarray, gt_occluded: np.ndarray, width_px: int,
                height_px: int) -> np.ndarray:
    """The frame each recorded query is first lost on, -1 if never: after its query frame, where its GT is
    visible and the prediction is called occluded, missing, or LOST_PX_256 or more off at 256x256 (a miss
    at every TAP-Vid threshold). gt_points [K, T, 2] and gt_occluded [K, T]: the recorded tracks' GT."""
    pred = np.array([[p if p is not None else (np.nan, np.nan) for p in row] for row in record["points_left"]],
                    np.float64).reshape(gt_points.shape)
    scale = np.array([256.0 / width_px, 256.0 / height_px])
    with np.errstate(invalid="ignore"):
        far = ~(np.linalg.norm((pred - gt_points) * scale, axis=-1) < LOST_PX_256)  # NaN counts as far
    after = np.arange(gt_points.shape[1])[None, :] > np.asarray(record["query_frame"])[:, None]
    lost = after & ~gt_occluded & (far | np.asarray(record["occluded_left"], bool))
    return np.where(lost.any(axis=1), np.argmax(lost, axis=1), -1)


def points_overlay_clip(dataset: Path, record: dict, out: Path, label: str) -> list[dict]:
    """Write the GIF of a points --json worst_video record to `out` (left view; GT green, prediction magenta,
    a line between them, red once lost); returns the marks drawn: [{frame, kind: "K point(s) lost"}], the
    frames where queries are first lost."""
    import cv2 as cv
    from PIL import Image

    dataset = Path(dataset)
    config = read_config(dataset / "config.yaml" if dataset.is_dir() else dataset)
    name = record["video"]
    entries = [v for s in config.subsets for v in s.videos if f"{v.case}/{v.video}" == name]
    if len(entries) != 1:
        raise InputError(f"{config.path}: {'no' if not entries else 'more than one'} video {name}, which the result "
                         f"file scores: is --dataset the dataset it was scored on?")
    video = load_points_video(name, entries[0].path)
    track = np.asarray(record["track"], np.int64)
    n_tracks, n_frames = video.tracks["occluded_left"].shape
    if len(track) and (track.min() < 0 or track.max() >= n_tracks):
        raise InputError(f"{entries[0].path / 'tracks.npz'}: the result file's worst_video.track names a track "
                         f"past its {n_tracks}")
    if any(len(row) != n_frames for row in record["points_left"]):
        raise InputError(f"{entries[0].path / 'tracks.npz'}: {n_frames} frames, the result file's worst_video "
                         f"tracks another number")
    gt = np.asarray(video.tracks["points_left"], np.float64)[track]
    gt_occ = np.asarray(video.tracks["occluded_left"], bool)[track]
    first_lost = lost_frames(record, gt, gt_occ, video.width_px, video.height_px)
    marks = {int(f): int(np.sum(first_lost == f)) for f in np.unique(first_lost[first_lost >= 0])}
    step = max(1, -(-n_frames // MAX_FRAMES))
    scale = min(3.0, WIDTH_PX / (2 * video.width_px))  # one view as large as in the box clips
    images, durations = [], []
    for f, left, _ in iter_rectified(video, config.is_to_rectify):
        if f >= n_frames:
            break
        if f % step and f not in marks:
            continue
        img = cv.resize(left, (round(video.width_px * scale), round(video.height_px * scale)),
                        interpolation=cv.INTER_AREA if scale < 1 else cv.INTER_NEAREST)
        for i in range(len(track)):
            if f < record["query_frame"][i]:
                continue
            g = None if gt_occ[i, f] else tuple(int(round(c * scale)) for c in gt[i, f])
            p = record["points_left"][i][f]
            p = None if p is None or record["occluded_left"][i][f] else tuple(int(round(c * scale)) for c in p)
            colour = FAIL_BGR if 0 <= first_lost[i] <= f else PRED_BGR
            if g and p:
                cv.line(img, g, p, colour, 1, cv.LINE_AA)
            if g:
                cv.circle(img, g, 3, GT_BGR, -1, cv.LINE_AA)
            if p:
                cv.circle(img, p, 3, (0, 0, 0), 2, cv.LINE_AA)  # a dark rim: the point reads over any texture
                cv.circle(img, p, 2, colour, -1, cv.LINE_AA)
        text = f"{label}  frame {f}" + (f"  {_lost(marks[f]).upper()}" if f in marks else "")
        _label(img, text, f in marks)
        images.append(Image.fromarray(img[..., ::-1]))
        durations.append(HOLD_MS if f in marks else FRAME_MS * step)
    if not images:
        raise InputError(f"{video.video_path}: no frame")
    _save_gif(images, durations, out)
    return [{"frame": f, "kind": _lost(k)} for f, k in sorted(marks.items())]


def _lost(k: int) -> str:
    return f"{k} point{'s' if k != 1 else ''} lost"
