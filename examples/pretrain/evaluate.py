"""Scoring the arms on a labelled set with synthsurg.points.score (TAP-Vid AJ, <delta_avg, OA at 256x256,
queries on each track's first visible frame, the `points` defaults), on all tracks and on tissue tracks.

Feature arms run the head over a video's features once per (temperature, radius) and keep each point's
best window similarity, so the occlusion threshold is chosen afterwards (the positions do not depend on
it). Classical trackers run through synthsurg.points.score.track_video, the path of `python -m synthsurg
points --tracker`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from examples.pretrain.data import Labelled
from examples.pretrain.model import HeadConfig, encode_frames, track_clip
from synthsurg.points import score as ps

THRESHOLDS = tuple(float(x) for x in np.round(np.arange(0.0, 0.96, 0.05), 2))
HEAD_GRID = ((0.02, 4), (0.05, 4), (0.1, 4), (0.05, 6))  # (temperature, window radius in cells)
METRICS = ("aj", "delta_avg", "oa")


def gt_of(v: Labelled, rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
    pts, occ = (v.points, v.occluded) if rows is None else (v.points[rows], v.occluded[rows])
    return {"points_left": pts, "occluded_left": occ}


def score_both(v: Labelled, points: np.ndarray, occluded: np.ndarray) -> dict[str, float]:
    """{aj, delta_avg, oa, tissue_aj, tissue_delta_avg, tissue_oa} of one video's predictions [N, T, ...]."""
    h, w = v.frames.shape[1:3]
    out = {}
    for prefix, rows in (("", None), ("tissue_", np.flatnonzero(v.tissue))):
        pl = points if rows is None else points[rows]
        oc = occluded if rows is None else occluded[rows]
        s = ps.score_video(gt_of(v, rows), {"points_left": pl, "occluded_left": oc}, "first", native_wh_px=(w, h))
        out.update({prefix + k: s.metrics[k] for k in METRICS})
    return out


def head_runs(net, videos: list[Labelled], grid=HEAD_GRID, device: str = "cpu"):
    """{(temperature, radius): [(positions [N, T, 2], best similarity [N, T]) per video]}."""
    out: dict = {g: [] for g in grid}
    for v in videos:
        feats = encode_frames(net, v.frames, device=device)
        q = ps.queries(v.occluded, "first")
        xy = v.points[q.track, q.frame]
        for g in grid:
            pos = np.full(v.points.shape, np.nan, np.float32)
            best = np.full(v.occluded.shape, -np.inf, np.float32)
            p, b = track_clip(feats, xy, q.frame, HeadConfig(g[0], g[1]))
            pos[q.track], best[q.track] = p, b
            out[g].append((pos, best))
    return out


def tune_head(net, val: list[Labelled], grid=HEAD_GRID, device: str = "cpu") -> tuple[HeadConfig, float, dict]:
    """The head config (temperature, radius, threshold) of the best mean val AJ, that AJ, and every config's."""
    runs = head_runs(net, val, grid, device)
    table = {}
    for g, per_video in runs.items():
        for th in THRESHOLDS:
            table[(g[0], g[1], th)] = float(np.mean([score_both(v, p, b < th)["aj"] for v, (p, b) in zip(val, per_video)]))
    best = max(table, key=table.get)
    return HeadConfig(*best), table[best], table


def score_head(net, videos: list[Labelled], cfg: HeadConfig, device: str = "cpu") -> dict[str, dict[str, float]]:
    """{video name: metrics} of one head config."""
    runs = head_runs(net, videos, ((cfg.temperature, cfg.radius_cells),), device)
    per = runs[(cfg.temperature, cfg.radius_cells)]
    return {v.name: score_both(v, p, b < cfg.threshold) for v, (p, b) in zip(videos, per)}


def val_aj(net, val: list[Labelled], cfg: HeadConfig = HeadConfig(), device: str = "cpu") -> float:
    """Mean val AJ of the default head's temperature and radius at its best threshold (early stopping)."""
    runs = head_runs(net, val, ((cfg.temperature, cfg.radius_cells),), device)[(cfg.temperature, cfg.radius_cells)]
    return max(float(np.mean([score_both(v, p, b < th)["aj"] for v, (p, b) in zip(val, runs)])) for th in THRESHOLDS)


# --------------------------------------------------------------------------------------------------
# classical trackers, through the streaming interface


def score_factory(factory, videos: list[tuple[Labelled, ps.PointsVideo]]) -> dict[str, dict[str, float]]:
    """{video name: metrics} of a point-tracker factory run by track_video (tracker errors raise)."""
    out = {}
    for lab, pv in videos:
        pred, errors = ps.track_video(pv, factory, "first")
        if errors:
            raise RuntimeError(f"{factory.name}: {errors[0]}")
        out[lab.name] = score_both(lab, pred["points_left"].astype(np.float64), pred["occluded_left"])
    return out


def with_threshold(cfg: HeadConfig, th: float) -> HeadConfig:
    return replace(cfg, threshold=th)
