"""Per-frame ground truth of the keypoints, from the simulation (never from the pixels).

visible: inside both rectified views, in front of both cameras, facing them, and not occluded:
  the first hit of a ray from each camera centre towards the point (against the rendered
  geometry: tools and tissue) lies no nearer than the point minus the occlusion tolerance.
difficult (a human could not label it reliably), when visible and any of:
  - image motion: the rectified left position moved more than difficult_motion_px since the last frame;
  - hidden sphere: more than difficult_hidden_fraction of the 2.5 mm patch around it is hidden;
  - highlight: the surface normal is within difficult_highlight_deg of the mirror direction between
    the scope's light and a camera (the wet surface reflects the light straight back: saturated).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Sequence

import numpy as np

from synthsurg.spec import TruthSpec
from synthsurg.format.gt_exact import KeypointFrame
from synthsurg.format.rectify import Rectification
from synthsurg.truth.boxes import labelling_box
from synthsurg.truth.keypoints import MaterialPoint, face_normals, positions, to_rectified
from synthsurg.world.timeline import FrameState

FirstHits = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

# unit-disk sample pattern (Fibonacci spiral) for the patch of the sphere around a keypoint
_N_PATCH = 32
_k = np.arange(_N_PATCH) + 0.5
PATCH_DISK = np.column_stack([np.sqrt(_k / _N_PATCH) * np.cos(_k * 2.399963), np.sqrt(_k / _N_PATCH) * np.sin(_k * 2.399963)])


def _occlusion(centres: np.ndarray, targets: np.ndarray, first_hits: FirstHits, tol_mm: float):
    """For each (camera, target): hit distance - target distance (negative: something is in front) and what."""
    n_cam, n_pt = len(centres), len(targets)
    o = np.repeat(centres, n_pt, 0)
    d = np.tile(targets, (n_cam, 1)) - o
    dist = np.linalg.norm(d, axis=1)
    t, what = first_hits(o, d)
    blocked = t < dist - tol_mm
    return blocked.reshape(n_cam, n_pt), what.reshape(n_cam, n_pt)


def label_frame(state: FrameState, points: list[MaterialPoint], faces: np.ndarray, rect: Rectification,
                width_px: int, height_px: int, spec: TruthSpec, first_hits: FirstHits,
                previous: list[KeypointFrame] | None, occluders: Sequence[str] = ()) -> list[KeypointFrame]:
    """Each point's label in this frame. occluders[i] names what tool i is as an occluder (`tool` where not
    given, or `suture`): the reason occluded_/hidden_ + that, or + `tissue`."""

    def by(code) -> str:
        return "tissue" if code <= 0 else (occluders[code - 1] if code - 1 < len(occluders) else "tool")

    x_world = positions(points, faces, state.tissue_mm)
    normals = face_normals(points, faces, state.tissue_mm)
    x_rect, uv_l, uv_r, in_front = to_rectified(x_world, state.world_from_left, rect)
    centres = np.stack([state.world_from_left[:3, 3], state.world_from_right[:3, 3]])
    light = state.world_from_light[:3, 3]
    blocked, what = _occlusion(centres, x_world, first_hits, spec.occlusion_tolerance_mm)
    # occlusion is that of a camera that has the point in view: what no view shows is not built
    # (render.cull), so a ray outside every view meets only part of the scene
    in_view = np.stack([in_front & (uv[:, 0] >= 0) & (uv[:, 0] <= width_px - 1) & (uv[:, 1] >= 0) &
                        (uv[:, 1] <= height_px - 1) for uv in (uv_l, uv_r)])
    blocked &= in_view
    out = []
    for k in range(len(points)):
        reasons = []
        if not in_view[:, k].all():
            reasons.append("out_of_view")
        to_cams = centres - x_world[k]
        if np.any(to_cams @ normals[k] <= 0):
            reasons.append("back_facing")
        if blocked[:, k].any():
            hits = what[blocked[:, k], k]
            reasons.append(f"occluded_{by(hits.max())}")  # a tool (the first) before tissue
        visible = not reasons
        difficult = False
        box_l = box_r = None
        if visible:
            if previous is not None and np.linalg.norm(uv_l[k] - np.array(previous[k].uv_left)) > spec.difficult_motion_px:
                reasons.append("motion")
            fraction, code = _hidden_fraction(x_world[k], normals[k], centres, first_hits, spec)
            if fraction > spec.difficult_hidden_fraction:
                reasons.append(f"hidden_{by(code)}")
            to_light = (light - x_world[k]) / np.linalg.norm(light - x_world[k])
            for c in to_cams:
                half = c / np.linalg.norm(c) + to_light
                half /= np.linalg.norm(half)
                if np.degrees(np.arccos(np.clip(half @ normals[k], -1, 1))) < spec.difficult_highlight_deg:
                    reasons.append("highlight")
                    break
            difficult = bool(reasons)
            box_l = labelling_box(rect.p1, x_rect[k], tuple(uv_l[k]), spec.sphere_radius_mm)
            box_r = labelling_box(rect.p2, x_rect[k], tuple(uv_r[k]), spec.sphere_radius_mm)
        out.append(KeypointFrame(tuple(map(float, uv_l[k])), tuple(map(float, uv_r[k])), tuple(map(float, x_rect[k])),
                                 visible, difficult, "+".join(reasons), box_l, box_r))
    return out


def _hidden_fraction(x: np.ndarray, n: np.ndarray, centres: np.ndarray, first_hits: FirstHits,
                     spec: TruthSpec) -> tuple[float, int]:
    """Largest share over the cameras of the sphere's surface patch (a disk of its radius in the tangent plane)
    hidden from a camera, and what hides most of it there: the surface code of the tool hiding most of it
    where tools hide at least half of it, else 0 (tissue: a lobe, a fold, another organ)."""
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    patch = x + spec.sphere_radius_mm * (PATCH_DISK[:, :1] * a + PATCH_DISK[:, 1:] * b)
    # the flat disk dips below a curved surface by a fraction of a mm: only clearer blockers count
    blocked, what = _occlusion(centres, patch, first_hits, max(spec.occlusion_tolerance_mm, 0.3 * spec.sphere_radius_mm))
    worst = int(blocked.mean(axis=1).argmax())
    codes = what[worst][blocked[worst] & (what[worst] > 0)]
    tool = int(np.bincount(codes).argmax()) if 2 * len(codes) >= blocked[worst].sum() > 0 else 0
    return float(blocked[worst].mean()), tool


def texture_contrast(texture: np.ndarray) -> np.ndarray:
    """Local standard deviation of a texture's grey level (a window of 1/48 of its size)."""
    import cv2 as cv

    grey = cv.cvtColor(texture, cv.COLOR_RGB2GRAY).astype(np.float32) / 255
    win = max(3, texture.shape[0] // 48) | 1
    mean = cv.blur(grey, (win, win))
    return np.sqrt(np.maximum(cv.blur(grey * grey, (win, win)) - mean * mean, 0))


def texel_values(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """An image's values at texture coordinates (n, 2) as Mitsuba's bitmap looks them up (u along its columns,
    v down its rows, repeating; the nearest texel)."""
    h, w = image.shape[:2]
    j = np.floor(np.mod(uv[:, 0], 1.0) * w).astype(np.int64).clip(0, w - 1)
    i = np.floor(np.mod(uv[:, 1], 1.0) * h).astype(np.int64).clip(0, h - 1)
    return image[i, j]


@dataclasses.dataclass(frozen=True, eq=False)
class TissueSurface:
    """What keypoints lie on: the tissue's faces and texture coordinates, and each part's texture
    (textures[face_part[f]] is face f's; face_part None: one texture)."""

    faces: np.ndarray
    uv: np.ndarray
    textures: Sequence[np.ndarray]
    face_part: np.ndarray | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class LabelContext:
    """What labelling a frame needs besides the frame: the rectified rig, the truth's rules and the ray casts."""

    rect: Rectification
    width_px: int
    height_px: int
    spec: TruthSpec
    first_hits: FirstHits


@dataclasses.dataclass(frozen=True, eq=False)
class KeypointSearch:
    """How many keypoints choose_keypoints returns and where it looks: n, then up to `extra` more (the next
    best); among n_candidates drawn near the middle of the view (anywhere in it if not central), within
    near_radius_mm of near_mm if given (where the instruments are aimed) when there is enough tissue there."""

    n: int
    extra: int = 0
    n_candidates: int = 300
    near_mm: np.ndarray | None = None
    near_radius_mm: float = 8.0
    central: bool = True


def choose_keypoints(state: FrameState, surface: TissueSurface, ctx: LabelContext, search: KeypointSearch,
                     rng: np.random.Generator,
                     more_difficulty: Callable[[list[KeypointFrame], list[MaterialPoint]], list[KeypointFrame]]
                     = lambda labels, points: labels) -> list[MaterialPoint]:
    """search.n material points on visible, well-textured tissue, then up to search.extra more (the first n do
    not depend on it). Each is clearly visible in frame 0 (after more_difficulty, e.g. smoke), so it has an
    anchor there."""
    from synthsurg.truth.keypoints import pick_keypoints

    faces, uv, textures, face_part = surface.faces, surface.uv, surface.textures, surface.face_part
    rect, width_px, height_px, spec, first_hits = ctx.rect, ctx.width_px, ctx.height_px, ctx.spec, ctx.first_hits
    n, extra, near_mm = search.n, search.extra, search.near_mm

    x_face = state.tissue_mm[faces].mean(axis=1)
    _, uv_l, _, front = to_rectified(x_face, state.world_from_left, rect)
    # near where the camera looks, which is where the instruments work (or anywhere in the view)
    half_w, half_h = (0.2, 0.25) if search.central else (0.5, 0.5)
    in_view = front & (np.abs(uv_l[:, 0] - width_px / 2) < half_w * width_px) & \
        (np.abs(uv_l[:, 1] - height_px / 2) < half_h * height_px)
    pool = np.flatnonzero(in_view)
    if near_mm is not None:
        close = np.flatnonzero(in_view & (np.linalg.norm(x_face[:, :2] - near_mm[:2], axis=1) < search.near_radius_mm))
        pool = close if len(close) >= 4 * n else pool
    if len(pool) == 0:
        return []
    picked = rng.choice(pool, size=min(search.n_candidates, len(pool)), replace=False)
    bary = rng.dirichlet([2.0, 2.0, 2.0], size=len(picked))
    cands = [MaterialPoint(int(f), tuple(map(float, b))) for f, b in zip(picked, bary)]
    labels = more_difficulty(label_frame(state, cands, faces, rect, width_px, height_px, spec, first_hits, None), cands)
    # texture contrast around each point: local standard deviation of its part's texture's grey level
    parts = np.zeros(len(picked), np.int64) if face_part is None else face_part[picked]
    pts_uv = np.einsum("kj,kjd->kd", bary, uv[faces[picked]])
    contrast = np.zeros(len(picked))
    for k in np.unique(parts):
        sel = parts == k
        contrast[sel] = texel_values(texture_contrast(textures[k]), pts_uv[sel])
    ok = np.array([lab.visible and not lab.difficult
                   and all(0 <= b[0] and 0 <= b[1] and b[0] + b[2] < width_px and b[1] + b[3] < height_px
                           for b in (lab.box_left, lab.box_right)) for lab in labels])
    scores = np.where(ok, contrast, -np.inf)
    keep = np.flatnonzero(np.isfinite(scores))
    chosen = pick_keypoints([cands[i] for i in keep], scores[keep], positions([cands[i] for i in keep], faces,
                            state.tissue_mm), n + extra, min_separation_mm=3 * spec.sphere_radius_mm)
    return chosen


def mark_difficult(labels: list[KeypointFrame], flags, reason: str) -> list[KeypointFrame]:
    """The visible keypoints whose flag is set become difficult, with `reason` added to their reasons."""
    return [dataclasses.replace(kf, difficult=True, reasons="+".join(filter(None, (kf.reasons, reason))))
            if kf.visible and flag else kf for kf, flag in zip(labels, flags)]


def short_gaps(frames: list[KeypointFrame], max_gap: int) -> list[int]:
    """Frames of runs of at most max_gap labelled (visible, not difficult) frames with unlabelled frames on
    both sides: an annotator marks a difficult span, not every other frame of it."""
    labelled = [kf.visible and not kf.difficult for kf in frames]
    out, start = [], None
    for i, ok in enumerate(labelled):
        if ok and start is None:
            start = i
        if not ok and start is not None:
            if start > 0 and i - start <= max_gap:
                out += range(start, i)
            start = None
    return out
