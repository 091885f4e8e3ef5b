"""Run a tracker over a video's anchors, as the SurgT benchmarking tool does, decoding it once.

The reference re-decodes and re-rectifies the whole video for every anchor of every keypoint.
Here each anchor is a state machine (AnchorRun) fed from one pass over the video, so each frame is
decoded and rectified once; the per-anchor records, and so every score, are the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from synthsurg.errors import InputError
from synthsurg.surgt import metrics as m
from synthsurg.format.surgt import (
    Box, Calibration, GTFrame, ResultsConfig, VideoEntry, VideoInfo, read_calibration, read_gt, read_info,
)
from synthsurg.format.rectify import Rectifier, stereo_rectify
from synthsurg.format.rules import clear, terminator_frame
from synthsurg.format.tracker import AnchorContext, TrackerFactory
from synthsurg.format.video import read_frames, split_stereo


@dataclass(frozen=True, eq=False)
class VideoData:
    path: Path
    info: VideoInfo
    calib: Calibration
    gt: tuple[tuple[GTFrame, ...], ...]  # per keypoint

    @property
    def video_path(self) -> Path:
        return self.path / self.info.name_video


def load_video(path: Path) -> VideoData:
    path = Path(path)
    info = read_info(path / "info.yaml")
    calib = read_calibration(path / "calibration.yaml")
    gt = tuple(tuple(read_gt(path / name)) for name in info.name_ground_truth)
    if not (path / info.name_video).is_file():
        raise InputError(f"{path / info.name_video}: file not found")
    return VideoData(path, info, calib, gt)


class _GuardedTracker:
    """Wraps a tracker: an exception or a malformed answer is reported once, then it predicts nothing."""

    def __init__(self, report: Callable[[str], None], where: str):
        self._report = report
        self._where = where
        self._tracker = None
        self.dead = False

    def start(self, factory: TrackerFactory, images, box_l: Box, box_r: Box, ctx: AnchorContext, frame: int) -> None:
        try:
            self._tracker = factory.make(images[0], images[1], box_l, box_r, ctx)
        except Exception as e:  # a user's tracker may raise anything
            self._fail(f"frame {frame}: tracker {factory.name!r} raised on init: {type(e).__name__}: {e}")

    def update(self, images, frame: int, name: str) -> tuple[Box | None, Box | None]:
        if self.dead:
            return None, None
        try:
            out = self._tracker.tracker_update(images[0], images[1])
        except Exception as e:
            self._fail(f"frame {frame}: tracker {name!r} raised: {type(e).__name__}: {e}")
            return None, None
        try:
            return _check_prediction(out)
        except ValueError as e:
            self._fail(f"frame {frame}: tracker {name!r} returned garbage: {e}")
            return None, None

    def _fail(self, msg: str) -> None:
        self.dead = True
        self._report(f"{self._where}, {msg}; scored as failed from there")


def _check_prediction(out) -> tuple[Box | None, Box | None]:
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        raise ValueError(f"expected (bbox_left or None, bbox_right or None), got {out!r:.80}")
    boxes = []
    for b in out:
        if b is None:
            boxes.append(None)
            continue
        try:
            vals = [float(x) for x in np.asarray(b, dtype=float).ravel()]
        except (TypeError, ValueError):
            raise ValueError(f"box {b!r:.60} is not numeric") from None
        if len(vals) != 4 or not all(math.isfinite(x) for x in vals) or vals[2] < 0 or vals[3] < 0:
            raise ValueError(f"box {b!r:.60} is not a finite (u, v, w, h) with w, h >= 0")
        boxes.append(tuple(vals))
    return boxes[0], boxes[1]


class AnchorRun:
    """One anchor of one keypoint: the reference's assess_anchor, one frame at a time."""

    def __init__(self, anchor: int, keypoint: int, gt: Sequence[GTFrame], q: np.ndarray, info: VideoInfo,
                 cfg: ResultsConfig, factory: TrackerFactory, report: Callable[[str], None], where: str):
        self.anchor = anchor
        self.keypoint = keypoint
        self.gt = gt
        self.terminator = terminator_frame(gt)
        self.q = q
        self.info = info
        self.cfg = cfg
        self.factory = factory
        self.tracker = _GuardedTracker(report, f"{where}, keypoint {keypoint}, anchor {anchor}")
        self.started = False
        self.fail_2d = False
        self.fail_3d = False
        self.subsequence: list[m.Score] | None = None  # EAO entries, from the init frame on
        self.iou_list: list = []
        self.iou_frames: list[int] = []  # the frame of each iou_list entry
        self.counted_frames: list[int] = []  # frames in the robustness denominator (visible or excess)
        self.success_frames: list[int] = []  # frames counted as 2D robust
        self.difficult_frames: list[int] = []  # visible but difficult frames after the init frame (not scored)
        self.init_frame: int | None = None
        self.fail_2d_frame: int | None = None  # the frame of the n-th miss in a row, 2D and 3D
        self.fail_3d_frame: int | None = None
        self.frame_iou: dict[int, float | None] = {}  # per scored frame: the IoU the protocol computed (None: no box)
        self.frame_err_3d: dict[int, float | None] = {}  # per scored frame: the 3D error in mm (None: none)
        self.boxes: dict[int, tuple[Box | None, Box | None]] = {}  # per frame: the tracker's (left, right) boxes
        self.err_2d: list = []
        self.err_3d: list = []
        self.rob_frames_2d = 0
        self.rob_frames_3d = 0
        self.n_excess = 0
        self.n_visible_not_difficult = 0
        self.miss_2d = 0
        self.miss_3d = 0

    @property
    def both_failed(self) -> bool:
        return self.fail_2d and self.fail_3d

    def needs_images(self, fc: int) -> bool:
        return fc >= self.anchor and not self.both_failed

    def step(self, fc: int, images) -> None:
        """Frame fc; images is None only once both 2D and 3D tracking have failed."""
        if fc < self.anchor:
            return
        g = self.gt[fc]
        if not self.started:
            if clear(g, self.info.width_px, self.info.height_px):
                self.started = True
                self.init_frame = fc
                self.subsequence = []
                ctx = AnchorContext(self.gt, fc, self.keypoint, str(self.info.name_video))
                self.tracker.start(self.factory, images, g.box_left, g.box_right, ctx, fc)
            return
        if g.difficult or not g.visible:
            self._add_score(None, fc)
            if g.visible:
                self.difficult_frames.append(fc)
        else:
            self.n_visible_not_difficult += 1
            self.counted_frames.append(fc)
            if self.fail_2d:
                # quirk kept: after a 2D-only failure, a visible frame adds this 0 and the 0 below
                self._add_score(0, fc)
        if self.both_failed:
            return
        p_l, p_r = self.tracker.update(images, fc, self.factory.name)
        self.boxes[fc] = (p_l, p_r)
        if g.difficult:
            return
        if not g.visible:
            if (p_l is not None and g.box_left is None) or (p_r is not None and g.box_right is None):
                self.n_excess += 1
                self.counted_frames.append(fc)
            return
        fail_2d, fail_3d, score = self._score(g, p_l, p_r, fc)
        self._add_score(score, fc)
        if fail_2d:  # the misses that made the failure do not count in accuracy or error
            self.iou_list = self.iou_list[:-self.cfg.n_misses_allowed]
            self.iou_frames = self.iou_frames[:-self.cfg.n_misses_allowed]
            self.err_2d = self.err_2d[:-self.cfg.n_misses_allowed]
            self.fail_2d = True
            self.fail_2d_frame = fc
        if fail_3d:
            self.err_3d = self.err_3d[:-self.cfg.n_misses_allowed]
            self.fail_3d = True
            self.fail_3d_frame = fc

    def _add_score(self, score: m.Score, fc: int) -> None:
        if fc <= self.terminator:
            self.subsequence.append(score)

    def _score(self, g: GTFrame, p_l: Box | None, p_r: Box | None, fc: int) -> tuple[bool, bool, float]:
        score = 0
        if p_l is not None and p_r is not None:
            if not self.fail_2d:
                self.err_2d.append(m.error_2d_px(g.box_left, p_l, g.box_right, p_r))
            if not self.fail_3d:
                e3 = m.error_3d_mm(self.q, g.box_left, p_l, g.box_right, p_r)
                self.err_3d.append(e3)
                self.frame_err_3d[fc] = None if isinstance(e3, str) else e3
                if e3 != m.NON_POSITIVE_DISPARITY and e3 <= self.cfg.err_3d_threshold_mm:
                    self.rob_frames_3d += 1
                    self.miss_3d = 0
                else:
                    self.miss_3d += 1
            if not self.fail_2d:
                i_l, i_r = m.iou(g.box_left, p_l), m.iou(g.box_right, p_r)
                score = float(np.mean([i_l, i_r]))
                self.iou_list.append(score)
                self.frame_iou[fc] = score
                self.iou_frames.append(fc)
                if i_l > self.cfg.iou_threshold and i_r > self.cfg.iou_threshold:
                    self.rob_frames_2d += 1
                    self.success_frames.append(fc)
                    self.miss_2d = 0
                else:
                    self.miss_2d += 1
        else:
            self.iou_list.append(m.NO_PREDICTION)
            self.iou_frames.append(fc)
            if not self.fail_2d:
                self.frame_iou[fc] = None
            if not self.fail_3d:
                self.frame_err_3d[fc] = None
            self.err_2d.append(m.NO_PREDICTION)
            self.err_3d.append(m.NO_PREDICTION)
            self.miss_2d += 1
            self.miss_3d += 1
        n = self.cfg.n_misses_allowed
        return (not self.fail_2d and self.miss_2d == n), (not self.fail_3d and self.miss_3d == n), score

    def records(self) -> FrameRecords:
        return FrameRecords({f: v for f, v in zip(self.iou_frames, self.iou_list) if not isinstance(v, str)},
                            frozenset(self.counted_frames), frozenset(self.success_frames),
                            frozenset(self.difficult_frames), self.anchor, self.init_frame, self.fail_2d_frame,
                            self.fail_3d_frame, self.frame_iou, self.frame_err_3d, self.boxes)

    def stats(self) -> m.Stats:
        return m.anchor_stats(self.iou_list, self.err_2d, self.err_3d, self.rob_frames_2d, self.rob_frames_3d,
                              self.n_visible_not_difficult, self.n_excess)


@dataclass(frozen=True)
class FrameRecords:
    """Which frames of one anchor counted how (for scores broken down by event type), and what the tracker
    did in each (for reports and overlays)."""

    ious: dict[int, float]  # frame -> IoU, for the frames in the accuracy
    counted: frozenset[int]  # frames in the robustness denominator
    success: frozenset[int]  # frames counted as 2D robust
    difficult: frozenset[int] = frozenset()  # visible frames left out as difficult
    anchor: int = 0
    init_frame: int | None = None  # the first clear frame from the anchor on (None: never initialised)
    fail_2d_frame: int | None = None
    fail_3d_frame: int | None = None
    frame_iou: dict[int, float | None] = field(default_factory=dict)  # every frame scored in 2D (None: no box)
    frame_err_3d: dict[int, float | None] = field(default_factory=dict)  # every frame scored in 3D (None: none)
    boxes: dict[int, tuple] = field(default_factory=dict)  # frame -> the tracker's (left, right) box or None


@dataclass(frozen=True)
class KeypointResult:
    keypoint: int
    anchors: tuple[int, ...]
    anchor_stats: tuple[m.Stats, ...]
    stats: m.Stats
    subsequences: tuple[tuple[m.Score, ...], ...]  # one per anchor whose tracker was initialised
    records: tuple[FrameRecords, ...] = ()  # one per anchor

    @property
    def curve(self) -> list[m.Score]:
        """The keypoint's merged sub-sequence: its single contribution to the EAO."""
        return m.eao_curve(self.subsequences)


@dataclass(frozen=True)
class VideoResult:
    case: str
    video: str
    keypoints: tuple[KeypointResult, ...]
    stats: m.Stats
    tracker_errors: tuple[str, ...]
    n_frames_decoded: int


def _views(frame: np.ndarray, fc: int, data: VideoData, rect: Rectifier | None):
    info = data.info
    vertical = info.video_stack == "vertical"
    expect = (info.width_px * (1 if vertical else 2), info.height_px * (2 if vertical else 1))
    if (frame.shape[1], frame.shape[0]) != expect:
        raise InputError(f"{data.video_path}: frame {fc} is {frame.shape[1]}x{frame.shape[0]}, "
                         f"info.yaml implies {expect[0]}x{expect[1]}")
    views = split_stereo(frame, info.video_stack, info.width_px, info.height_px)
    return rect(*views) if rect is not None else views


def evaluate_video(entry: VideoEntry, factory: TrackerFactory, cfg: ResultsConfig, is_to_rectify: bool = True,
                   only: tuple[int, int] | None = None, on_frame: Callable[[], None] | None = None) -> VideoResult:
    """Score one video: every (keypoint, anchor) from one pass, or just `only=(keypoint, anchor index)`."""
    data = load_video(entry.path)
    info = data.info
    if len(entry.anchors) != len(data.gt):
        raise InputError(f"{entry.path}: config lists anchors for {len(entry.anchors)} keypoint(s), "
                         f"info.yaml names {len(data.gt)} gt file(s)")
    rect = Rectifier.from_calibration(data.calib, info.width_px, info.height_px) if is_to_rectify else None
    q = rect.rect.q if rect else stereo_rectify(data.calib, info.width_px, info.height_px).q
    errors: list[str] = []
    where = f"{entry.path}"
    runs = [[AnchorRun(a, k, data.gt[k], q, info, cfg, factory, errors.append, where)
             for i, a in enumerate(anchors) if only is None or (k, i) == only]
            for k, anchors in enumerate(entry.anchors)]
    flat = [r for rs in runs for r in rs]
    next_fc = 0  # the first frame not yet stepped
    for fc, frame in enumerate(read_frames(data.video_path)):
        if all(r.both_failed for r in flat):
            break  # nobody needs pixels any more; the rest is bookkeeping
        for k, g in enumerate(data.gt):
            if fc >= len(g):
                raise InputError(f"{entry.path / info.name_ground_truth[k]}: ground truth has {len(g)} frames, "
                                 f"the video has more (frame {fc})")
        images = None
        if any(r.needs_images(fc) for r in flat):
            images = _views(frame, fc, data, rect)
        for r in flat:
            if not r.both_failed:
                r.step(fc, images)
            elif fc <= r.terminator:
                r.step(fc, None)
        next_fc = fc + 1
        if on_frame:
            on_frame()
    # the video ended (runs that have not failed in both stop, as in the reference) or all failed
    for r in flat:  # after a double failure the reference walks on to the terminator frame without frames
        if r.both_failed:
            for f in range(next_fc, r.terminator + 1):
                r.step(f, None)
    kp_results = []
    for k, rs in enumerate(runs):
        a_stats = tuple(r.stats() for r in rs)
        kp_results.append(KeypointResult(
            keypoint=k, anchors=tuple(r.anchor for r in rs), anchor_stats=a_stats, stats=m.merge_stats(a_stats),
            subsequences=tuple(tuple(r.subsequence) for r in rs if r.subsequence is not None),
            records=tuple(r.records() for r in rs),
        ))
    return VideoResult(entry.case, entry.video, tuple(kp_results), m.merge_stats([k.stats for k in kp_results]),
                       tuple(errors), next_fc)
