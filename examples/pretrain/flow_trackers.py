"""Classical point trackers from dense optical flow, in the streaming point-tracker interface
(synthsurg.format.tracker): DIS, Farneback and RLOF (opencv-contrib's dense RLOF) flow chained frame to
frame. Each point moves by the forward flow at its position; it is predicted occluded where the backward
flow at its new position misses where it came from by more than fb_threshold_px (it keeps being followed).

The flow of a frame pair is cached for the trackers of one video, which all see the same frames
(track_video starts one tracker per query frame).
"""

from __future__ import annotations

import hashlib

import cv2 as cv
import numpy as np

_CACHE: dict[tuple, np.ndarray] = {}
_CACHE_MAX = 8


def _key(im: np.ndarray) -> bytes:
    return hashlib.blake2b(np.ascontiguousarray(im).data, digest_size=16).digest()


def _dis(a, b):
    return cv.DISOpticalFlow_create(cv.DISOPTICAL_FLOW_PRESET_MEDIUM).calc(
        cv.cvtColor(a, cv.COLOR_BGR2GRAY), cv.cvtColor(b, cv.COLOR_BGR2GRAY), None)


def _farneback(a, b):
    return cv.calcOpticalFlowFarneback(cv.cvtColor(a, cv.COLOR_BGR2GRAY), cv.cvtColor(b, cv.COLOR_BGR2GRAY), None,
                                       0.5, 3, 15, 3, 5, 1.2, 0)


def _rlof(a, b):
    return cv.optflow.calcOpticalFlowDenseRLOF(a, b, None)


METHODS = {"dis": _dis, "farneback": _farneback, "rlof": _rlof}


def flow(method: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dense flow [H, W, 2] from BGR image a to b, cached by the images' contents."""
    key = (method, _key(a), _key(b))
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_MAX:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = METHODS[method](a, b)
    return _CACHE[key]


def sample_flow(f: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear flow [N, 2] at points [N, 2] (x, y), clamped to the image."""
    m = pts.astype(np.float32).reshape(1, -1, 2)
    out = cv.remap(f, m[..., 0], m[..., 1], cv.INTER_LINEAR, borderMode=cv.BORDER_REPLICATE)
    return out.reshape(-1, 2).astype(np.float64)


class FlowPointTracker:
    """Chained dense flow with a forward-backward check (module docstring)."""

    method = "dis"

    def __init__(self, im_left, im_right, query_points_left, fb_threshold_px: float = 1.0):
        self.prev = np.ascontiguousarray(im_left)
        self.points = np.asarray(query_points_left, np.float64).reshape(-1, 2).copy()
        self.fb_threshold_px = fb_threshold_px

    def update(self, im_left, im_right):
        cur = np.ascontiguousarray(im_left)
        h, w = cur.shape[:2]
        fwd = flow(self.method, self.prev, cur)
        bwd = flow(self.method, cur, self.prev)
        nxt = self.points + sample_flow(fwd, self.points)
        nxt[:, 0] = nxt[:, 0].clip(0, w - 1)
        nxt[:, 1] = nxt[:, 1].clip(0, h - 1)
        back = nxt + sample_flow(bwd, nxt)
        visible = np.linalg.norm(back - self.points, axis=1) <= self.fb_threshold_px
        self.points, self.prev = nxt, cur
        return self.points.copy(), visible


class DISPointTracker(FlowPointTracker):
    method = "dis"


class FarnebackPointTracker(FlowPointTracker):
    method = "farneback"


class RLOFPointTracker(FlowPointTracker):
    method = "rlof"
