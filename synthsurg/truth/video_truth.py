"""The ground truth of one video, built frame by frame from the simulation: keypoint labels (with the
difficulty that smoke and blood add), event types, point tracks; then, at the end, the spans an
annotator marks and the anchors. Rendering only lends it ray casts (first_hits) against the geometry."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from synthsurg.format.gt_exact import KeypointFrame
from synthsurg.format.rectify import Rectification
from synthsurg.format.rules import anchors, subsequence_lengths
from synthsurg.format.tracks import tracks_arrays
from synthsurg.rng import child_rng
from synthsurg.truth.dense import SurfaceHits, cast, rectified_rays_camera
from synthsurg.truth.events import frame_types
from synthsurg.truth.keypoints import MaterialPoint, positions
from synthsurg.truth.labels import FirstHits, KeypointSearch, LabelContext, TissueSurface, choose_keypoints, label_frame, \
    mark_difficult, short_gaps
from synthsurg.truth.tracks import CANDIDATES, SAMPLE_EVERY_FRAMES, TrackPoints, sample_track_points, track_frame
from synthsurg.world.smoke import smoke_density
from synthsurg.world.timeline import FrameState, World


RESERVE = 1  # keypoints drawn and labelled per kept one beyond truth.draw_candidates, in case those cannot be scored


def smoke_seed(seed: int, video: int, attempt: int = 0) -> int:
    """The seed of a video's smoke; a redraw (attempt > 0) draws other smoke."""
    keys = ("smoke",) if attempt < 2 else ("smoke", attempt)
    return int(child_rng(seed, "video", video, *keys).integers(2 ** 31))


def image_difficulty(labels: list[KeypointFrame], points: list[MaterialPoint], world: World, t_s: float,
                     smoke_seed: int) -> list[KeypointFrame]:
    """Difficulty from what the image formation hides, on top of the geometry's: visible keypoints behind
    haze denser than truth.difficult_smoke (reason smoke), or under blood thicker than truth.difficult_blood
    (reason blood)."""
    spec, w, h = world.spec, world.rig.width_px, world.rig.height_px
    if spec.optics.smoke:
        haze = [spec.optics.smoke * float(smoke_density(kf.uv_left[0] / w, kf.uv_left[1] / h, t_s,
                                                        np.random.default_rng(smoke_seed))) for kf in labels]
        labels = mark_difficult(labels, [x > spec.truth.difficult_smoke for x in haze], "smoke")
    if world.blood is not None:
        rest = positions(points, world.tissue.faces, world.tissue.vertices_mm)
        labels = mark_difficult(labels, world.blood.at(rest[:, 0], rest[:, 1], t_s) > spec.truth.difficult_blood, "blood")
    return labels


def pick_points(world: World, state: FrameState, rect: Rectification, first_hits: FirstHits, n: int, seed: int,
                video: int, smoke: int, attempt: int = 0, anywhere: bool = False) -> list[MaterialPoint]:
    """The candidates for n keypoints, n x truth.draw_candidates (the first n are a one-candidate draw's), then
    n x RESERVE reserves (the next best): fewer only where there is too little visible tissue. Clearly visible
    in frame 0, clear of smoke and blood there unless those leave fewer than n, near the middle of the view and
    where the instruments are aimed (anywhere in the view if `anywhere`); a redraw (attempt > 0) draws others."""
    rig = world.rig
    keys = ("keypoints",) if attempt == 0 else ("keypoints", attempt)

    surface = TissueSurface(world.tissue.faces, world.tissue.uv, [m.albedo for m in world.maps],
                            world.tissue.face_part() if len(world.tissue.parts) > 1 else None)
    ctx = LabelContext(rect, rig.width_px, rig.height_px, world.spec.truth, first_hits)
    search = KeypointSearch(n, extra=n * (world.spec.truth.draw_candidates - 1 + RESERVE),
                            near_mm=world.target_mm if world.passes and not anywhere else None, central=not anywhere)

    def draw(more_difficulty):
        return choose_keypoints(state, surface, ctx, search, child_rng(seed, "video", video, *keys), more_difficulty)

    points = draw(lambda labels, cands: image_difficulty(labels, cands, world, state.t_s, smoke))
    return points if len(points) >= n else draw(lambda labels, cands: labels)


def image_motion_px(labels: list[KeypointFrame], previous: list[KeypointFrame] | None) -> float:
    """Largest displacement of the labelled keypoints (every one drawn) in the rectified left view since the
    last frame."""
    if previous is None:
        return 0.0
    return max((float(np.hypot(a.uv_left[0] - b.uv_left[0], a.uv_left[1] - b.uv_left[1]))
                for a, b in zip(labels, previous)), default=0.0)


@dataclass(frozen=True)
class KeypointTruth:
    """One keypoint's finished truth: per-frame labels (spans marked), anchors, per-frame event types."""

    point: MaterialPoint
    frames: tuple[KeypointFrame, ...]
    anchors: tuple[int, ...]
    event_types: tuple[frozenset[str], ...]

    def longest_subsequence(self) -> int:
        """Frames from the first anchor to the last clear frame (0 without an anchor)."""
        return max(subsequence_lengths([kf.gt() for kf in self.frames], self.anchors), default=0)


def can_be_scored(kp: KeypointTruth, need: int) -> bool:
    """It has an anchor followed by `need` frames up to its last clear one."""
    return bool(kp.anchors) and kp.longest_subsequence() >= need


def keep_followable(keypoints: list[KeypointTruth], n: int, need: int, draw_candidates: int) -> list[KeypointTruth]:
    """The n of a video's drawn keypoints (pick_points': n x draw_candidates candidates, then the reserves) that
    an annotator who watched it would keep, in draw order: those that can be scored first; of those the
    candidates visible and not difficult in the most frames, then the reserves in draw order (each stands in
    for a candidate that cannot be scored, as a redraw would, without its render)."""
    def rank(i: int) -> tuple:
        kp, reserve = keypoints[i], i >= n * draw_candidates
        clear = 0 if reserve else sum(kf.visible and not kf.difficult for kf in kp.frames)
        return not can_be_scored(kp, need), reserve, -clear, i

    return [keypoints[i] for i in sorted(sorted(range(len(keypoints)), key=rank)[:n])]


class VideoTruth:
    """Feed it every frame in order (label), then finish() it."""

    def __init__(self, world: World, rect: Rectification, points: list[MaterialPoint], smoke: int,
                 track_points: TrackPoints | None):
        self.world, self.rect, self.points, self.smoke, self.track_points = world, rect, points, smoke, track_points
        self.all_faces = (world.tissue.faces, *(m.faces for m in world.tool_meshes))
        self.frames: list[list[KeypointFrame]] = [[] for _ in points]
        self.event_types: list[list[frozenset[str]]] = [[] for _ in points]
        self.track_frames: list[tuple] = []

    @property
    def previous(self) -> list[KeypointFrame] | None:
        return [frames[-1] for frames in self.frames] if self.frames and self.frames[0] else None

    def label(self, state: FrameState, first_hits: FirstHits) -> list[KeypointFrame]:
        """The keypoints' labels in this frame (call once per frame, in order, with the renderer at `state`)."""
        world, rig, spec = self.world, self.world.rig, self.world.spec
        faces = world.tissue.faces
        labels = image_difficulty(label_frame(state, self.points, faces, self.rect, rig.width_px, rig.height_px,
                                              spec.truth, first_hits, self.previous, world.occluders),
                                  self.points, world, state.t_s, self.smoke)
        x = positions(self.points, faces, state.tissue_mm)
        for k, kf in enumerate(labels):
            pressed = any(np.hypot(x[k, 0] - cx, x[k, 1] - cy) < 2 * spec.motion.push_radius_mm
                          for cx, cy, _ in state.contacts)
            self.frames[k].append(kf)
            self.event_types[k].append(frozenset(frame_types(kf.reasons, pressed)))
        if self.track_points is not None:
            self.track_frames.append(track_frame(state, self.track_points, self.all_faces, self.rect, rig.width_px,
                                                 rig.height_px, first_hits, spec.truth.occlusion_tolerance_mm))
        return labels

    def finish(self) -> tuple[list[KeypointTruth], dict[str, np.ndarray] | None]:
        """Per keypoint: labels with the short gaps of difficult spans marked (events stay per frame, as
        simulated), and anchors; the track arrays (None without tracks)."""
        spec, rig = self.world.spec, self.world.rig
        out = []
        for point, frames, types in zip(self.points, self.frames, self.event_types):
            frames = list(frames)
            for f in short_gaps(frames, spec.truth.span_gap_frames):
                frames[f] = mark_difficult([frames[f]], [True], "span")[0]
            a = anchors([kf.gt() for kf in frames], rig.width_px, rig.height_px, spec.truth.anchor_spacing_frames)
            out.append(KeypointTruth(point, tuple(frames), tuple(a), tuple(types)))
        tracks = None
        if self.track_points is not None:
            p = self.track_points
            tracks = tracks_arrays(self.track_frames, p.shape, p.face, p.bary)
        return out, tracks


def track_points_for(world: World, rect: Rectification, n: int, seed: int, video: int,
                     update: Callable[[FrameState], None], surface_hits: SurfaceHits) -> TrackPoints | None:
    """n track points drawn from what the rectified left view shows every SAMPLE_EVERY_FRAMES frames (None: no
    tracks). Moves the renderer (update) through those frames and leaves it at frame 0."""
    if not n:
        return None
    rng = child_rng(seed, "video", video, "tracks")
    frames = range(0, world.n_frames, SAMPLE_EVERY_FRAMES)
    per_frame = -(-CANDIDATES * n // len(frames))
    hits = []
    for f in frames:
        state = world.state(f)
        update(state)
        pixels = rng.uniform(0, 1, (per_frame, 2)) * [rect.width_px - 1, rect.height_px - 1]  # inside the view
        h = cast(state, 0, rectified_rays_camera(rect, 0, pixels), surface_hits)
        hits.append((h.what, h.face, h.bary))
    update(world.state(0))
    return sample_track_points(hits, n, rng)
