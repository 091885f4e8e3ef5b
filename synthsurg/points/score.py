"""Scoring predicted point tracks against a dataset's exact tracks: `python -m synthsurg points`.

The ground truth of a video is its tracks.npz (synthsurg.format.tracks): points_left/right [N, T, 2]
rectified pixels, occluded_left/right [N, T], depth_mm [N, T]. The predictions come from a file
(read_predictions) or from a streaming point tracker run over the video (track_video; the interface is
synthsurg.format.tracker.PointTracker).

Queries (the GT's, as tapnet samples them; evaluation_datasets.py sample_queries_first / _strided):
  first    one query per track, on its first frame visible in the left view; tracks never visible are
           not scored. Q = N rows (row i is track i; rows of never-visible tracks are ignored).
  strided  every QUERY_STRIDE = 5 frames (0, 5, 10, ...), one query per track visible there, ordered by
           frame, then track: Q = the number of such (frame, track) pairs, one row each (`queries`).

Predictions file: one .npz, per video (VIDEO = `CASE/VIDEO`, e.g. `case_1/2`, as the folders are named):
  VIDEO/points_left    float [Q, T, 2]  (x, y) rectified pixels, left view
  VIDEO/occluded_left  bool  [Q, T]     (or 0/1 integers) True: predicted occluded
  VIDEO/points_right   float [Q, T, 2]  optional, right view: 3D by triangulation (Q matrix)
Coordinates must be finite wherever the point is predicted visible, except on a query's own frame (its
position is given, not scored); elsewhere NaN is allowed and counts as a miss.

Metrics per video, then overall (labels as in the table and the JSON):
  aj, delta_avg, oa    TAP-Vid (synthsurg.points.metrics.tapvid_metrics): identity-matched, every scored
                       frame (mode first: after the query; strided: all but the query), left view;
                       thresholds 1, 2, 4, 8, 16 px, strictly `<`, at 256x256 (both tracks rescaled from
                       W x H) or native pixels (native_px). delta_avg is TAP-Vid's <delta^x_avg
                       (average_pts_within_thresh), aj the average Jaccard, oa the occlusion accuracy.
                       Overall: the plain mean over videos (tapnet).
  stir_2d_nearest      STIR's 2D delta_avg: end points only (the last frame), thresholds 4, 8, 16, 32,
  stir_2d_identity     64 native px, `<=`; `nearest` is STIR's own matching (each predicted end point to
                       its nearest GT end point), `identity` each prediction to its own track's end. The
                       end points are the queries before the last frame whose track is visible (left) on
                       it; predicted occlusion is ignored (STIR's trackers give positions only). Overall:
                       the distances of all videos pooled (STIR), not a mean.
  stir_2d_canvas_*     the same in the STIR challenge's pixels: both end points mapped onto its 1280x1024
                       canvas as export --format stir maps the view (scaled by min(1280 / W, 1024 / H),
                       centred), where STIRMetrics' 4-64 px thresholds are meant.
  delta_avg_3d         (with points_right) identity-matched 3D: the fraction of scored frames with the GT
                       visible in both views whose 3D error is `<=` 2, 4, 8, 16, 32 mm (STIR's 3D
                       thresholds), averaged over thresholds; predicted occlusion ignored, like
                       pts_within. Overall: the mean over the videos with a right view.
  stir_3d_nearest      STIR's 3D delta_avg: end points visible in both views, thresholds 2, 4, 8, 16,
  stir_3d_identity     32 mm, `<=`, matched as in 2D. Overall: pooled.
3D points: the GT's from depth_mm and points_left (X = (x - cx) Z / f, Y = (y - cy) Z / f, in the
rectified left camera frame of Q); the prediction's triangulated from the disparity d = x_left - x_right
with the rectification's Q (Z = f B / d); d <= 0 (no point in front of the rig) is a miss.

Counts beside the metrics: n_queries, n_end_points_2d and n_end_points_3d (the STIR end points), and with
--json every threshold's value: jaccard_K, pts_within_K (K = 1..16), stir_2d_[canvas_]{nearest,identity}_delta_K
(K = 4..64), delta_3d_K and stir_3d_{nearest,identity}_delta_K (K = 2..32).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.npz import load_npz, read_member
from synthsurg.format.rectify import Rectifier, stereo_rectify
from synthsurg.format.surgt import Calibration, read_calibration, read_info
from synthsurg.format.tracker import PointContext, PointTrackerFactory
from synthsurg.format.tracks import read_tracks
from synthsurg.format.video import stereo_frames
from synthsurg.points import metrics as pm
from synthsurg.points.exports.stir import Canvas

QUERY_STRIDE = 5
"""Strided queries every 5 frames, as tapnet's TAP-Vid evaluation (sample_queries_strided, query_stride=5)."""
PRED_FIELDS = ("points_left", "occluded_left", "points_right")
MODES = pm.QUERY_MODES

TAPVID_KEYS = ("aj", "delta_avg", "oa")
STIR_2D_KEYS = ("stir_2d_nearest", "stir_2d_identity", "stir_2d_canvas_nearest", "stir_2d_canvas_identity")
KEYS_3D = ("delta_avg_3d", "stir_3d_nearest", "stir_3d_identity")
LABELS = {"aj": "AJ", "delta_avg": "<d avg", "oa": "OA", "stir_2d_nearest": "STIR2D nn", "stir_2d_identity": "STIR2D id",
          "stir_2d_canvas_nearest": "STIRc nn", "stir_2d_canvas_identity": "STIRc id",
          "delta_avg_3d": "d3D avg", "stir_3d_nearest": "STIR3D nn", "stir_3d_identity": "STIR3D id"}
LEGEND_2D = (
    "AJ, <d avg, OA: TAP-Vid (identity-matched, every scored frame, left view, thresholds 1-16 px, '<', {px});\n"
    "STIR2D nn / id: STIR 2D delta_avg at the last frame (4-64 native px, '<='), nearest-neighbour end-point\n"
    "matching (STIR's own) / each track against its own end point (identity); STIRc nn / id: the same on the\n"
    "STIR challenge's 1280x1024 canvas (the view scaled by min(1280 / W, 1024 / H), as export --format stir\n"
    "writes it and STIRMetrics scores it)")
LEGEND_3D = (
    "d3D avg: identity-matched 3D delta_avg over every scored frame (2-32 mm, '<='); STIR3D nn / id: STIR 3D\n"
    "delta_avg at the last frame (2-32 mm, '<='), matched as in 2D")


# --------------------------------------------------------------------------------------------------
# Queries


@dataclass(frozen=True, eq=False)
class Queries:
    """The GT's query points: query i follows GT track `track[i]` from frame `frame[i]`."""

    track: np.ndarray  # int64 [Q]
    frame: np.ndarray  # int64 [Q]
    mode: str
    n_rows: int  # rows a prediction has: N in mode first, Q in strided

    @property
    def rows(self) -> np.ndarray:
        """The prediction row of each query."""
        return self.track if self.mode == "first" else np.arange(len(self.track))

    def __len__(self) -> int:
        return len(self.track)


def queries(occluded_left, mode: str) -> Queries:
    """The queries of a video from its GT occlusion [N, T] (left view): see the module docstring."""
    occ = np.asarray(occluded_left, bool)
    if mode not in MODES:
        raise InputError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
    n, t = occ.shape
    if mode == "first":
        visible = ~occ
        track = np.flatnonzero(visible.any(axis=1))
        return Queries(track.astype(np.int64), np.argmax(visible[track], axis=1).astype(np.int64), mode, n)
    frames, tracks = [], []
    for f in range(0, t, QUERY_STRIDE):
        idx = np.flatnonzero(~occ[:, f])
        tracks.append(idx)
        frames.append(np.full(len(idx), f))
    track = np.concatenate(tracks).astype(np.int64) if tracks else np.zeros(0, np.int64)
    frame = np.concatenate(frames).astype(np.int64) if frames else np.zeros(0, np.int64)
    return Queries(track, frame, mode, len(track))


def query_points_tyx(gt: Mapping[str, np.ndarray], q: Queries) -> np.ndarray:
    """[Q, 3] (t, y, x): TAP-Vid's query points, the GT left position on each query's frame."""
    xy = np.asarray(gt["points_left"], np.float64)[q.track, q.frame]
    return np.stack([q.frame.astype(np.float64), xy[:, 1], xy[:, 0]], axis=-1) if len(q) else np.zeros((0, 3))


# --------------------------------------------------------------------------------------------------
# 3D


def gt_points_3d(q_matrix: np.ndarray, points_left, depth_mm) -> np.ndarray:
    """GT 3D points [..., 3] mm in the rectified left camera frame, from the left pixel and the depth."""
    q = np.asarray(q_matrix, np.float64)
    cx, cy, f = -q[0, 3], -q[1, 3], q[2, 3]
    p = np.asarray(points_left, np.float64)
    z = np.asarray(depth_mm, np.float64)
    return np.stack([(p[..., 0] - cx) * z / f, (p[..., 1] - cy) * z / f, z], axis=-1)


def triangulate(q_matrix: np.ndarray, points_left, points_right) -> np.ndarray:
    """3D points [..., 3] from rectified left/right pixels: Q @ (x_l, y_l, x_l - x_r, 1), dehomogenised;
    inf where the disparity is not positive (nothing in front of the rig), NaN where an input is NaN."""
    q = np.asarray(q_matrix, np.float64)
    pl = np.asarray(points_left, np.float64)
    pr = np.asarray(points_right, np.float64)
    d = pl[..., 0] - pr[..., 0]
    h = np.stack([pl[..., 0], pl[..., 1], d, np.ones_like(d)], axis=-1) @ q.T
    with np.errstate(invalid="ignore", divide="ignore"):
        xyz = h[..., :3] / h[..., 3:4]
    bad = (d <= 0) | ~(h[..., 3] > 0) & np.isfinite(d)
    return np.where(bad[..., None], np.inf, xyz)


def _dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):
        return np.sqrt(np.sum(np.square(a - b), axis=-1))


# --------------------------------------------------------------------------------------------------
# Scoring one video


@dataclass(frozen=True, eq=False)
class VideoScore:
    name: str
    metrics: dict[str, float]
    per_video_keys: tuple[str, ...]  # averaged over videos overall (the rest of `metrics` is pooled)
    distances: dict[str, np.ndarray] = field(default_factory=dict)  # STIR end-point distances, pooled overall


def _check_predictions(pred: Mapping[str, np.ndarray], q: Queries, n_frames: int, where: str) -> dict[str, np.ndarray]:
    out = {}
    for name in PRED_FIELDS:
        if name not in pred:
            if name == "points_right":
                continue
            raise InputError(f"{where}: missing {name}")
        a = np.asarray(pred[name])
        shape = (q.n_rows, n_frames, 2) if name.startswith("points") else (q.n_rows, n_frames)
        if a.shape != shape:
            rows = "N tracks" if q.mode == "first" else "Q strided queries"
            raise InputError(f"{where}/{name}: shape {a.shape}, expected {shape} ({rows}, T frames{', 2' if len(shape) == 3 else ''})")
        if name.startswith("points"):
            if a.dtype.kind not in "fiu":
                raise InputError(f"{where}/{name}: must be numeric, got dtype {a.dtype}")
            a = a.astype(np.float64)
        else:
            if a.dtype.kind == "b":
                pass
            elif a.dtype.kind in "iuf" and np.all((a == 0) | (a == 1)):
                a = a.astype(bool)
            else:
                raise InputError(f"{where}/{name}: must be bool (or 0/1), got dtype {a.dtype}")
        out[name] = a
    # finite where predicted visible, on the scored rows, except on a query's own frame
    rows = q.rows
    need = ~out["occluded_left"][rows]
    need[np.arange(len(q)), q.frame] = False
    for name in ("points_left", "points_right"):
        if name in out:
            bad = need & ~np.all(np.isfinite(out[name][rows]), axis=-1)
            if bad.any():
                i, f = np.argwhere(bad)[0]
                raise InputError(f"{where}/{name}: non-finite coordinates at row {rows[i]}, frame {f}, where the point "
                                 f"is predicted visible")
    return out


def score_video(gt: Mapping[str, np.ndarray], pred: Mapping[str, np.ndarray], mode: str = "first", *,
                native_wh_px: tuple[int, int], native_px: bool = False, q_matrix: np.ndarray | None = None,
                name: str = "video", where: str | None = None) -> VideoScore:
    """Every metric of one video (module docstring). gt: tracks.npz arrays (points_left, occluded_left,
    and for 3D points_right unused, occluded_right, depth_mm); pred: the video's predictions (Q rows, see
    queries). native_wh_px: one view's size (TAP-Vid rescales to 256x256 unless native_px). q_matrix:
    the rectification's Q, needed when pred has points_right."""
    gt_occ_all = np.asarray(gt["occluded_left"], bool)
    n, t = gt_occ_all.shape
    q = queries(gt_occ_all, mode)
    p = _check_predictions(pred, q, t, where or name)
    rows = q.rows
    gt_pts = np.asarray(gt["points_left"], np.float64)[q.track]
    gt_occ = gt_occ_all[q.track]
    pred_pts = p["points_left"][rows]
    pred_occ = p["occluded_left"][rows]
    out: dict[str, float] = {"n_queries": float(len(q))}
    if len(q):
        tap = pm.tapvid_metrics(query_points_tyx(gt, q)[None], gt_occ[None], gt_pts[None], pred_occ[None],
                                np.nan_to_num(pred_pts, nan=np.inf, posinf=np.inf, neginf=np.inf)[None], mode,
                                native_wh_px=None if native_px else native_wh_px)
        tap = {k: float(v[0]) for k, v in tap.items()}
    else:  # nothing visible: every TAP-Vid ratio is 0/0
        tap = {k: math.nan for k in ["occlusion_accuracy", "average_jaccard", "average_pts_within_thresh"]
               + [f"pts_within_{k:g}" for k in pm.TAPVID_THRESHOLDS_PX] + [f"jaccard_{k:g}" for k in pm.TAPVID_THRESHOLDS_PX]}
    out.update(aj=tap["average_jaccard"], delta_avg=tap["average_pts_within_thresh"], oa=tap["occlusion_accuracy"])
    for k in pm.TAPVID_THRESHOLDS_PX:
        out[f"jaccard_{k:g}"] = tap[f"jaccard_{k:g}"]
    for k in pm.TAPVID_THRESHOLDS_PX:
        out[f"pts_within_{k:g}"] = tap[f"pts_within_{k:g}"]
    per_video = ["aj", "delta_avg", "oa"] + [f"jaccard_{k:g}" for k in pm.TAPVID_THRESHOLDS_PX] + \
        [f"pts_within_{k:g}" for k in pm.TAPVID_THRESHOLDS_PX]

    end = t - 1
    before_end = q.frame < end
    distances: dict[str, np.ndarray] = {}
    sel = before_end & ~gt_occ_all[q.track, end]
    gt_end_ids = np.unique(q.track[sel])
    d_id = _dist(pred_pts[sel, end], gt_pts[sel, end])
    d_nn = pm.stir_end_point_distances(np.asarray(gt["points_left"], np.float64)[gt_end_ids, end],
                                       pred_pts[sel, end], "nearest") if sel.any() else np.zeros(0)
    distances["stir_2d_nearest"], distances["stir_2d_identity"] = d_nn, d_id
    canvas = Canvas.of(*native_wh_px)  # STIR's own pixels: the view as export --format stir writes it
    gt_end_c, pred_end_c = canvas.points(gt_pts[sel, end]), canvas.points(pred_pts[sel, end])
    distances["stir_2d_canvas_identity"] = _dist(pred_end_c, gt_end_c)
    distances["stir_2d_canvas_nearest"] = pm.stir_end_point_distances(
        canvas.points(np.asarray(gt["points_left"], np.float64)[gt_end_ids, end]), pred_end_c, "nearest") \
        if sel.any() else np.zeros(0)
    out["n_end_points_2d"] = float(sel.sum())

    if "points_right" in p:
        if q_matrix is None:
            raise ValueError("score_video: points_right given but no q_matrix")
        gt_vis3 = ~gt_occ_all & ~np.asarray(gt["occluded_right"], bool)
        gt3 = gt_points_3d(q_matrix, gt["points_left"], gt["depth_mm"])  # [N, T, 3]
        pred3 = triangulate(q_matrix, pred_pts, p["points_right"][rows])  # [Q, T, 3]
        mask = pm.tapvid_evaluation_mask(q.frame, t, mode) & gt_vis3[q.track] if len(q) else np.zeros((0, t), bool)
        d3 = _dist(pred3, gt3[q.track])[mask]
        acc = pm.stir_threshold_accuracy(d3, pm.STIR_THRESHOLDS_3D_MM)
        out["delta_avg_3d"] = acc["delta_avg"]
        for k in pm.STIR_THRESHOLDS_3D_MM:
            out[f"delta_3d_{k:g}"] = acc[f"delta_{k:g}"]
        per_video += ["delta_avg_3d"] + [f"delta_3d_{k:g}" for k in pm.STIR_THRESHOLDS_3D_MM]
        sel3 = before_end & gt_vis3[q.track, end]
        ids3 = np.unique(q.track[sel3])
        distances["stir_3d_identity"] = _dist(pred3[sel3, end], gt3[q.track[sel3], end])
        distances["stir_3d_nearest"] = pm.stir_end_point_distances(gt3[ids3, end], pred3[sel3, end], "nearest") \
            if sel3.any() else np.zeros(0)
        out["n_end_points_3d"] = float(sel3.sum())
    out.update(_stir(distances))
    return VideoScore(name, out, tuple(per_video), distances)


def _stir(distances: Mapping[str, np.ndarray]) -> dict[str, float]:
    out = {}
    for key in STIR_2D_KEYS + ("stir_3d_nearest", "stir_3d_identity"):
        if key in distances:
            thr = pm.STIR_THRESHOLDS_2D_PX if "_2d_" in key else pm.STIR_THRESHOLDS_3D_MM
            acc = pm.stir_threshold_accuracy(distances[key], thr)
            out[key] = acc["delta_avg"]
            for k in thr:
                out[f"{key}_delta_{k:g}"] = acc[f"delta_{k:g}"]
    return out


def overall(videos: Sequence[VideoScore]) -> dict[str, float]:
    """The data set's numbers: TAP-Vid and delta_avg_3d averaged over videos (tapnet), STIR's pooled over
    videos (STIRMetrics), counts summed. The 3D numbers are over the videos that have them (a predictions
    file gives a right view for every video or none; a tracker may fail before it gave one)."""
    if not videos:
        raise InputError("no videos to score")

    def union(keys_of) -> list[str]:
        return list(dict.fromkeys(k for v in videos for k in keys_of(v)))

    out = {k: float(sum(v.metrics[k] for v in videos if k in v.metrics))
           for k in union(lambda v: v.metrics) if k.startswith("n_")}
    for k in union(lambda v: v.per_video_keys):
        out[k] = float(np.mean([v.metrics[k] for v in videos if k in v.per_video_keys]))
    for key in union(lambda v: v.distances):
        out.update(_stir({key: np.concatenate([v.distances[key] for v in videos if key in v.distances])}))
    return out


# --------------------------------------------------------------------------------------------------
# A dataset's videos


@dataclass(frozen=True, eq=False)
class PointsVideo:
    name: str  # CASE/VIDEO
    path: Path
    width_px: int
    height_px: int
    video_stack: str
    video_path: Path
    calib: Calibration
    q_matrix: np.ndarray
    tracks: dict[str, np.ndarray]


def load_points_video(name: str, folder: Path) -> PointsVideo:
    folder = Path(folder)
    if not (folder / "tracks.npz").is_file():
        raise InputError(f"{folder / 'tracks.npz'}: file not found (a dataset with point tracks is made with "
                         f"generate --tracks N)")
    info = read_info(folder / "info.yaml")
    calib = read_calibration(folder / "calibration.yaml")
    tracks = read_tracks(folder)
    q = stereo_rectify(calib, info.width_px, info.height_px).q
    return PointsVideo(name, folder, info.width_px, info.height_px, info.video_stack, folder / info.name_video, calib, q,
                       tracks)


def score_points_video(video: PointsVideo, pred: Mapping[str, np.ndarray], mode: str, native_px: bool = False,
                       source: str = "") -> VideoScore:
    """score_video on a dataset's video; `source` (the predictions file) prefixes bad-input messages."""
    return score_video(video.tracks, pred, mode, native_wh_px=(video.width_px, video.height_px), native_px=native_px,
                       q_matrix=video.q_matrix, name=video.name,
                       where=f"{source}: {video.name}" if source else video.name)


TISSUE_KEYS = TAPVID_KEYS + tuple(f"{m}_{k:g}" for m in ("jaccard", "pts_within") for k in pm.TAPVID_THRESHOLDS_PX)


def tissue_scores(video: PointsVideo, pred: Mapping[str, np.ndarray], mode: str, native_px: bool = False) -> dict:
    """The TAP-Vid numbers (TISSUE_KEYS) over the tracks on the tissue alone (tracks.npz `shape` 0), the
    queries and prediction rows of the others left out; NaN where no tissue track has a query."""
    tracks = video.tracks
    tissue = np.asarray(tracks["shape"]) == 0
    rows = tissue if mode == "first" else tissue[queries(tracks["occluded_left"], mode).track]
    gt = {k: np.asarray(tracks[k])[tissue] for k in ("points_left", "occluded_left")}
    sub = {k: np.asarray(pred[k])[rows] for k in ("points_left", "occluded_left")}
    got = score_video(gt, sub, mode, native_wh_px=(video.width_px, video.height_px), native_px=native_px,
                      name=video.name).metrics
    return {k: got[k] for k in TISSUE_KEYS}


def video_scores(video: PointsVideo, pred: Mapping[str, np.ndarray] | None, make_factory=None, mode: str = "first",
                 rectify: bool = True, native_px: bool = False, source: str = ""
                 ) -> tuple[dict[str, np.ndarray], list[str], VideoScore, dict]:
    """One video's predictions (given, or from the tracker `make_factory()` makes), tracker errors, scores and
    tissue-only scores: the unit of work `points --jobs N` runs in a process."""
    errors: list[str] = []
    if pred is None:
        pred, errors = track_video(video, make_factory(), mode, rectify)
    return pred, errors, score_points_video(video, pred, mode, native_px, source), tissue_scores(video, pred, mode,
                                                                                                native_px)


def read_predictions(path: Path, names: Sequence[str], known: Sequence[str] = ()) -> dict[str, dict[str, np.ndarray]]:
    """The predictions file (module docstring) as {CASE/VIDEO: {field: array}} for the videos `names`;
    a missing video, an unknown field, or a video that is in neither `names` nor `known` is an InputError."""
    path = Path(path)
    with load_npz(path) as z:
        keys = list(z.files)
        out: dict[str, dict[str, np.ndarray]] = {}
        for key in keys:
            video, _, fld = key.rpartition("/")
            if fld not in PRED_FIELDS or not video:
                raise InputError(f"{path}: array {key!r} is not CASE/VIDEO/FIELD with FIELD one of {', '.join(PRED_FIELDS)}")
            if video not in names and video not in known:
                raise InputError(f"{path}: predictions for {video!r}, which is not a video of the dataset")
            if video in names:
                out.setdefault(video, {})[fld] = read_member(z, path, key)
    for name in names:
        if name not in out:
            raise InputError(f"{path}: no predictions for video {name} (expected {name}/points_left and "
                             f"{name}/occluded_left)")
    with_right = [n for n in names if "points_right" in out[n]]
    if with_right and len(with_right) != len(names):
        missing = next(n for n in names if n not in with_right)
        raise InputError(f"{path}: points_right given for {with_right[0]} but not for {missing} (all videos or none)")
    return {n: out[n] for n in names}


def write_predictions(path: Path, per_video: Mapping[str, Mapping[str, np.ndarray]]) -> None:
    """Write predictions in the file layout read_predictions reads."""
    from synthsurg.files import write_npz

    write_npz(Path(path), {f"{name}/{k}": np.asarray(v) for name, d in per_video.items() for k, v in d.items()})


# --------------------------------------------------------------------------------------------------
# Running a streaming point tracker


def iter_rectified(video: PointsVideo, rectify: bool = True) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """(frame, left, right) of a video: decoded with OpenCV, split, rectified as the evaluator does."""
    rect = Rectifier.from_calibration(video.calib, video.width_px, video.height_px) if rectify else None
    for f, (left, right) in enumerate(stereo_frames(video.video_path, video.video_stack, video.width_px,
                                                    video.height_px, rect)):
        yield f, np.ascontiguousarray(left), np.ascontiguousarray(right)


def _check_output(out, n: int, arity: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    if not isinstance(out, (tuple, list)) or len(out) not in (2, 3):
        raise ValueError(f"expected (points_left [N, 2], visible [N]) or (..., points_right [N, 2]), got {out!r:.80}")
    if arity is not None and len(out) != arity:
        raise ValueError(f"returned {len(out)} values, earlier {arity}")
    try:
        pts = np.asarray(out[0], dtype=np.float64)
        vis_raw = np.asarray(out[1])
        right = None if len(out) == 2 else np.asarray(out[2], dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("points are not numeric") from None
    if pts.shape != (n, 2):
        raise ValueError(f"points_left has shape {pts.shape}, expected ({n}, 2)")
    if vis_raw.shape != (n,):
        raise ValueError(f"visible has shape {vis_raw.shape}, expected ({n},)")
    if vis_raw.dtype.kind == "b":
        vis = vis_raw
    elif vis_raw.dtype.kind in "iuf" and np.all((vis_raw == 0) | (vis_raw == 1)):
        vis = vis_raw.astype(bool)
    else:
        raise ValueError(f"visible must be bool (or 0/1), got {vis_raw!r:.60}")
    if right is not None and right.shape != (n, 2):
        raise ValueError(f"points_right has shape {right.shape}, expected ({n}, 2)")
    for label, a in (("points_left", pts), ("points_right", right)):
        if a is not None and not np.all(np.isfinite(a[vis])):
            raise ValueError(f"{label} not finite where visible")
    return pts, vis, right


class _GuardedPointTracker:
    """One tracker for one group of queries: an exception or a malformed answer is reported once, then
    its points are predicted occluded (NaN) for the rest of the video."""

    def __init__(self, factory: PointTrackerFactory, report: Callable[[str], None], where: str):
        self.factory = factory
        self._report = report
        self._where = where
        self._tracker = None
        self.arity: int | None = None
        self.dead = False

    def start(self, left, right, query_xy: np.ndarray, ctx: PointContext, frame: int) -> None:
        try:
            self._tracker = self.factory.make(left, right, query_xy.copy(), ctx)
        except Exception as e:  # a user's tracker may raise anything
            self._fail(f"frame {frame}: point tracker {self.factory.name!r} raised on init: {type(e).__name__}: {e}")

    def update(self, left, right, frame: int, n: int, arity: int | None):
        if self.dead:
            return None
        try:
            out = self._tracker.update(left, right)
        except Exception as e:
            self._fail(f"frame {frame}: point tracker {self.factory.name!r} raised: {type(e).__name__}: {e}")
            return None
        try:
            return _check_output(out, n, arity)
        except ValueError as e:
            self._fail(f"frame {frame}: point tracker {self.factory.name!r} returned garbage: {e}")
            return None

    def _fail(self, msg: str) -> None:
        self.dead = True
        self._report(f"{self._where}, {msg}; scored as failed from there")


def track_video(video: PointsVideo, factory: PointTrackerFactory, mode: str = "first", rectify: bool = True,
                on_frame: Callable[[], None] | None = None) -> tuple[dict[str, np.ndarray], list[str]]:
    """Run a streaming point tracker over one video: the queries are grouped by their frame and one tracker
    is started per group on that frame (with the GT left positions as its query points), then updated on
    every later frame. Returns the predictions (the file layout: points_left, occluded_left and, when the
    trackers give it, points_right) and the tracker errors (one line each; the failed tracker's points are
    predicted occluded from there). On and before a query's frame the point is the query point (visible)
    and NaN (occluded); a streaming tracker does not see the past, so strided mode penalises it there."""
    tracks = video.tracks
    n, t = np.asarray(tracks["occluded_left"]).shape
    q = queries(tracks["occluded_left"], mode)
    gt_left = np.asarray(tracks["points_left"], np.float64)
    pts = np.full((q.n_rows, t, 2), np.nan)
    right = np.full((q.n_rows, t, 2), np.nan)
    occ = np.ones((q.n_rows, t), bool)
    rows = q.rows
    groups: dict[int, np.ndarray] = {}
    for i, f in enumerate(q.frame):
        groups.setdefault(int(f), []).append(i)
    groups = {f: np.asarray(ix) for f, ix in groups.items()}
    errors: list[str] = []
    live: list[tuple[_GuardedPointTracker, np.ndarray]] = []
    arity: list[int | None] = [None]
    n_decoded = 0
    for f, left_im, right_im in iter_rectified(video, rectify):
        if f >= t:
            raise InputError(f"{video.path / 'tracks.npz'}: tracks have {t} frames, the video has more (frame {f})")
        n_decoded = f + 1
        for tracker, ix in live:
            r = tracker.update(left_im, right_im, f, len(ix), arity[0])
            if r is None:
                continue
            p_l, vis, p_r = r
            if arity[0] is None:
                arity[0] = 2 if p_r is None else 3
            pts[rows[ix], f] = p_l
            occ[rows[ix], f] = ~vis
            if p_r is not None:
                right[rows[ix], f] = p_r
        if f in groups:
            ix = groups[f]
            query_xy = gt_left[q.track[ix], f]
            tracker = _GuardedPointTracker(factory, errors.append,
                                           f"{video.path}, {len(ix)} queries of frame {f}")
            ctx = PointContext(tracks, f, tuple(int(k) for k in q.track[ix]), video.name)
            tracker.start(left_im, right_im, query_xy, ctx, f)
            pts[rows[ix], f] = query_xy
            occ[rows[ix], f] = False
            live.append((tracker, ix))
        if on_frame:
            on_frame()
    if n_decoded < t:
        raise InputError(f"{video.video_path}: {n_decoded} frames decoded, tracks.npz has {t}")
    out = {"points_left": pts.astype(np.float32), "occluded_left": occ}
    if arity[0] == 3:
        out["points_right"] = right.astype(np.float32)
    return out, errors


# --------------------------------------------------------------------------------------------------
# Report


def _fmt(v: float | None) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"


def table(per_video: Sequence[VideoScore], total: Mapping[str, float], mode: str, native_px: bool) -> str:
    has_3d = "delta_avg_3d" in total
    keys = TAPVID_KEYS + STIR_2D_KEYS + (KEYS_3D if has_3d else ())
    name_w = max([len("overall")] + [len(v.name) for v in per_video])
    head = f"{'video':<{name_w}}  {'queries':>7}  " + "  ".join(f"{LABELS[k]:>9}" for k in keys)
    lines = [f"point tracks, mode {mode}", head, "-" * len(head)]
    for v in list(per_video) + [VideoScore("overall", dict(total), ())]:
        lines.append(f"{v.name:<{name_w}}  {int(v.metrics['n_queries']):>7}  "
                     + "  ".join(f"{_fmt(v.metrics.get(k)):>9}" for k in keys))
    lines.append(LEGEND_2D.format(px="native px" if native_px else "at 256x256") + (";\n" + LEGEND_3D if has_3d else ""))
    return "\n".join(lines)


SCHEMA_VERSION = 3
"""The layout of `points --json` (docs/report.md); 2 added the tissue-only scores and the presets, 3 the
worst video's predicted tracks."""
WORST_POINTS = 64
"""`points --json` keeps the predictions of this many of the worst video's queries (evenly spaced over its
queries): what the report's overlay clip draws."""


def worst_video(per_video: Sequence[VideoScore], preds: Mapping[str, Mapping[str, np.ndarray]],
                tracks: Mapping[str, Mapping[str, np.ndarray]], mode: str, k: int = WORST_POINTS) -> dict | None:
    """The video of lowest AJ and, for up to k of its queries, the GT track and query frame of each and
    its predicted left-view track (x, y rectified px, null where not finite; occluded 0/1): the JSON's
    `worst_video`. None when no video has an AJ."""
    scored = [v for v in per_video if not math.isnan(v.metrics.get("aj", math.nan))]
    if not scored:
        return None
    v = min(scored, key=lambda s: s.metrics["aj"])
    q = queries(tracks[v.name]["occluded_left"], mode)
    pick = np.unique(np.linspace(0, len(q) - 1, min(k, len(q))).round().astype(np.int64))
    pts = np.round(np.asarray(preds[v.name]["points_left"], np.float64)[q.rows[pick]], 2)
    xy = [[[float(x), float(y)] if math.isfinite(x) and math.isfinite(y) else None for x, y in row] for row in pts]
    occ = np.asarray(preds[v.name]["occluded_left"]).astype(bool)[q.rows[pick]].astype(int).tolist()
    return {"video": v.name, "aj": float(v.metrics["aj"]), "track": q.track[pick].tolist(),
            "query_frame": q.frame[pick].tolist(), "points_left": xy, "occluded_left": occ}


def to_json(per_video: Sequence[VideoScore], total: Mapping[str, float], mode: str, native_px: bool,
            source: str, tracker_errors: Sequence[str] = (), tissue: Mapping[str, Mapping[str, float]] | None = None,
            presets: Mapping[str, str] | None = None, worst: dict | None = None) -> dict:
    """Every number of the table and each threshold's; with `tissue` (video -> tissue_scores) those and
    their mean over the videos that have a tissue query (their count: n_videos); `presets`: video -> the
    preset it was generated with (a generated dataset); `worst`: worst_video's record."""
    def clean(d):
        return {k: (None if isinstance(v, float) and math.isnan(v) else int(v) if k.startswith("n_") else v)
                for k, v in d.items()}

    out = {"schema_version": SCHEMA_VERSION}
    if tissue is not None:  # the overall: the mean over the videos with a tissue query (the others are all NaN)
        scored = [d for d in tissue.values() if not all(math.isnan(d[k]) for k in TISSUE_KEYS)]
        overall = {k: float(np.mean([d[k] for d in scored])) if scored else math.nan for k in TISSUE_KEYS}
        out["tissue"] = {"videos": {n: clean(d) for n, d in tissue.items()},
                         "overall": clean(overall) | {"n_videos": len(scored)}}
    if presets:
        out["presets"] = dict(presets)
    if worst is not None:
        out["worst_video"] = worst
    return out | {
        "mode": mode, "source": source,
        "tapvid_thresholds_px": list(pm.TAPVID_THRESHOLDS_PX),
        "tapvid_pixels": "native" if native_px else "256x256",
        "stir_thresholds_2d_px": list(pm.STIR_THRESHOLDS_2D_PX), "stir_thresholds_3d_mm": list(pm.STIR_THRESHOLDS_3D_MM),
        "labels": {k: LABELS[k] for k in LABELS},
        "videos": {v.name: clean(v.metrics) for v in per_video},
        "overall": clean(dict(total)),
        "tracker_errors": list(tracker_errors),
    }
