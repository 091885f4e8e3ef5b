"""Dense per-pixel ground truth in the rectified views, by casting a ray through every pixel centre
against the rendered geometry (exact, not anti-aliased).

Each pixel's first hit is a material point (shape, triangle, barycentric): its z in the rectified
left camera frame is the depth; the same material point at the previous and next frame, projected
into the rectified left view, gives the backward and forward optical flow. Flow is given for every
surface point, also where it is hidden in the other frame (as Kubric does); occlusion per point is
in tracks.npz, and forward/backward consistency marks it per pixel (see consistent_flow).

dense.npz, one per video (an .npz that np.load reads lazily, written one member at a time):
  depth_left_FFFFFF, depth_right_FFFFFF   float32 (H, W)  mm, z in the rectified frame; NaN: nothing hit
  shape_left_FFFFFF, shape_right_FFFFFF   int8 (H, W)  -1 nothing, 0 tissue, i + 1 tool i (tool mask: > 0)
  flow_forward_FFFFFF, flow_backward_FFFFFF  float32 (H, W, 2)  left view, (dx, dy) px to the next /
      previous frame; NaN where nothing is hit, and on the last / first frame
  focal_baseline_px_mm  float64 ()  f * B of the rectified pair: disparity_px = f * B / depth_mm, exact
      in both views (rectified cameras share axes and z; CALIB_ZERO_DISPARITY)
  n_frames, width_px, height_px  int64 ()
Pixel (i, j) is row i, column j, at OpenCV coordinates (x = j, y = i).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from synthsurg.surgt.rectify import Rectification
from synthsurg.world.timeline import FrameState

SurfaceHits = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
VIEWS = ("left", "right")


def pixel_grid(width_px: int, height_px: int) -> np.ndarray:
    """(H*W, 2) OpenCV pixel centres (x, y), row-major."""
    y, x = np.mgrid[0:height_px, 0:width_px]
    return np.column_stack([x.ravel(), y.ravel()]).astype(np.float64)


def rectified_rays_camera(rect: Rectification, view: int) -> np.ndarray:
    """(H*W, 3) directions, in the raw camera frame of the view, through each rectified pixel centre."""
    p = (rect.p1, rect.p2)[view]
    r = (rect.r1, rect.r2)[view]
    uv1 = np.column_stack([pixel_grid(rect.width_px, rect.height_px), np.ones(rect.width_px * rect.height_px)])
    return uv1 @ np.linalg.inv(p[:, :3]).T @ r  # x_cam = R^T x_rect


def focal_baseline(rect: Rectification) -> float:
    return float(-rect.p2[0, 3])


@dataclass(frozen=True, eq=False)
class ViewHits:
    what: np.ndarray  # (n,) -1 nothing, 0 tissue, i + 1 tool i
    face: np.ndarray  # (n,)
    bary: np.ndarray  # (n, 3)


def cast(state: FrameState, view: int, rays_camera: np.ndarray, surface_hits: SurfaceHits) -> ViewHits:
    pose = (state.world_from_left, state.world_from_right)[view]
    _, what, face, uv = surface_hits(np.broadcast_to(pose[:3, 3], rays_camera.shape), rays_camera @ pose[:3, :3].T)
    return ViewHits(what, face, np.column_stack([1 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]]))


def hit_positions(hits: ViewHits, state: FrameState, faces: tuple[np.ndarray, ...]) -> np.ndarray:
    """(n, 3) world positions of the hit material points on the state's surfaces; NaN where nothing."""
    out = np.full((len(hits.what), 3), np.nan)
    for code, (vertices, tri) in enumerate(zip((state.tissue_mm, *state.tools_mm), faces)):
        m = hits.what == code
        out[m] = np.einsum("kj,kjd->kd", hits.bary[m], vertices[tri[hits.face[m]]])
    return out


def _rectified_left(x_world: np.ndarray, state: FrameState, rect: Rectification) -> tuple[np.ndarray, np.ndarray]:
    """Rectified left pixels and z of world points."""
    left_from_world = np.linalg.inv(state.world_from_left)
    x_rect = (x_world @ left_from_world[:3, :3].T + left_from_world[:3, 3]) @ rect.r1.T
    p = x_rect @ rect.p1[:, :3].T + rect.p1[:, 3]
    return p[:, :2] / p[:, 2:3], x_rect[:, 2]


def dense_frame(previous: FrameState | None, state: FrameState, following: FrameState | None,
                hits: tuple[ViewHits, ViewHits], faces: tuple[np.ndarray, ...], rect: Rectification) -> dict:
    """One frame's dense arrays (names without the frame suffix; see the module docstring)."""
    h, w = rect.height_px, rect.width_px
    out = {}
    for view, name in enumerate(VIEWS):
        # the right rectified camera shares the left one's axes, so z in the left frame is its depth too
        _, z = _rectified_left(hit_positions(hits[view], state, faces), state, rect)
        out[f"depth_{name}"] = z.astype(np.float32).reshape(h, w)
        out[f"shape_{name}"] = hits[view].what.astype(np.int8).reshape(h, w)
    grid = pixel_grid(w, h)
    for name, other in (("flow_forward", following), ("flow_backward", previous)):
        if other is None:
            out[name] = np.full((h, w, 2), np.nan, np.float32)
            continue
        uv, _ = _rectified_left(hit_positions(hits[0], other, faces), other, rect)
        out[name] = (uv - grid).astype(np.float32).reshape(h, w, 2)
    return out


def consistent_flow(forward: np.ndarray, backward_next: np.ndarray, tol_px: float = 0.5) -> np.ndarray:
    """(H, W) bool: the forward flow lands inside the view where the next frame's backward flow
    (bilinear) leads back to within tol_px, i.e. the point is seen in both frames."""
    import cv2 as cv

    h, w = forward.shape[:2]
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    tx, ty = x + forward[..., 0], y + forward[..., 1]
    back = cv.remap(backward_next, np.nan_to_num(tx), np.nan_to_num(ty), cv.INTER_LINEAR, borderMode=cv.BORDER_REPLICATE)
    with np.errstate(invalid="ignore"):
        inside = (tx >= 0) & (tx <= w - 1) & (ty >= 0) & (ty <= h - 1)
        return inside & (np.hypot(tx + back[..., 0] - x, ty + back[..., 1] - y) < tol_px)


@dataclass(frozen=True, eq=False)
class DenseFrame:
    depth_left: np.ndarray
    depth_right: np.ndarray
    shape_left: np.ndarray
    shape_right: np.ndarray
    flow_forward: np.ndarray
    flow_backward: np.ndarray
    focal_baseline_px_mm: float

    @property
    def disparity_left(self) -> np.ndarray:
        return self.focal_baseline_px_mm / self.depth_left

    @property
    def disparity_right(self) -> np.ndarray:
        return self.focal_baseline_px_mm / self.depth_right

    @property
    def tool_mask_left(self) -> np.ndarray:
        return self.shape_left > 0

    @property
    def tool_mask_right(self) -> np.ndarray:
        return self.shape_right > 0


class DenseReader:
    """Frames of a video folder's dense.npz, read lazily: `len(reader)`, `reader[f]` -> DenseFrame."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / "dense.npz"
        self._z = np.load(self.path)
        self.n_frames = int(self._z["n_frames"])
        self.width_px, self.height_px = int(self._z["width_px"]), int(self._z["height_px"])
        self.focal_baseline_px_mm = float(self._z["focal_baseline_px_mm"])

    def __len__(self) -> int:
        return self.n_frames

    def __getitem__(self, f: int) -> DenseFrame:
        if not 0 <= f < self.n_frames:
            raise IndexError(f"{self.path}: frame {f} not in 0..{self.n_frames - 1}")
        z = self._z
        return DenseFrame(*(z[f"{name}_{f:06d}"] for name in ("depth_left", "depth_right", "shape_left", "shape_right",
                                                              "flow_forward", "flow_backward")),
                          self.focal_baseline_px_mm)

    def close(self) -> None:
        self._z.close()

    def __enter__(self) -> "DenseReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
