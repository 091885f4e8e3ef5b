"""The frame loop of one video, in stages: simulate + label (VideoTruth, frame by frame), render, and
sinks (video, dense maps) fed per frame, all inside an atomic folder; then the truth files.

render_video is a pure function of (spec, seed, video index, folder): executors add no state.
A kept keypoint that cannot be scored (no anchor followed by enough clear frames) is replaced by a reserve
drawn with it; failing that, it is redrawn, then the smoke with it, deterministically from the seed; a video
is never written unscorable.
"""

from __future__ import annotations

import math
from contextlib import nullcontext
from pathlib import Path
from typing import Callable

import numpy as np

from synthsurg.errors import InputError
from synthsurg.files import atomic_folder
from synthsurg.format import dense as dense_format
from synthsurg.format.rectify import Rectification, stereo_rectify
from synthsurg.format.surgt import VideoInfo
from synthsurg.outputs import VideoOutputs
from synthsurg.rng import child_rng
from synthsurg.spec import SceneSpec
from synthsurg.truth import dense
from synthsurg.truth.keypoints import MaterialPoint
from synthsurg.truth.video_truth import KeypointTruth, VideoTruth, can_be_scored, image_motion_px, keep_followable, \
    pick_points, smoke_seed, track_points_for
from synthsurg.world.rig import ideal_view
from synthsurg.world.timeline import World, build_world, subframe_offsets
from synthsurg.writers import VIDEO_NAME, DenseSink, VideoSink, write_truth

NEAR_DRAWS = 8  # keypoint draws in the middle of the view, where the instruments are aimed
MAX_DRAWS = 16  # draws in all (the later ones anywhere in the view; the smoke is redrawn from the third on)


class Unscorable(Exception):
    """A kept keypoint has no anchor followed by enough clear frames."""


def render_frame(renderer, world: World, f: int, exposure: float, motion_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The frame's stereo pair; where motion is fast, the mean of sub-frames spread over the exposure.

    Leaves the renderer at a sub-frame's state: call it after the frame's ray casts."""
    o = world.spec.optics
    if not (o.motion_blur_px and motion_px > o.motion_blur_px):
        return renderer.render_srgb8(f, exposure)
    offsets = subframe_offsets(o)
    total = None
    for j, offset in enumerate(offsets):
        renderer.update(world.state(f, offset))
        pair = renderer.render_srgb8(f * 32 + j, exposure)
        total = [p.astype(np.float32) for p in pair] if total is None else [t + p for t, p in zip(total, pair)]
    return tuple((t / len(offsets) + 0.5).astype(np.uint8) for t in total)  # type: ignore[return-value]


def scored_frames_needed(spec: SceneSpec) -> int:
    return math.ceil(spec.truth.min_scored_fraction * (spec.video.n_frames - 1))


def render_video(spec: SceneSpec, seed: int, index: int, final: Path, video_id: str, outputs: VideoOutputs,
                 on_frames: Callable[[int], None] = lambda n: None) -> None:
    """Render video `index` of the dataset into the folder `final`, atomically, with what `outputs` asks
    for. on_frames(n): n frames done (negative when a redraw starts the video again)."""
    from synthsurg.render.optics import Endoscope

    n_keypoints = outputs.n_keypoints
    world, rect, views, renderer = _scene(spec, seed, index, spec.video.spp, outputs.variant)
    rig = world.rig

    def endoscope(smoke: int) -> Endoscope:
        return Endoscope(spec.optics, views, spec.video.stack, rig.width_px, rig.height_px, spec.video.fps_hz,
                         lambda f: child_rng(seed, "video", index, "noise", f), smoke)

    names = tuple(f"gt_rectified_{k}.yaml" for k in range(n_keypoints))
    info = VideoInfo(spec.video.stack, rig.width_px, rig.height_px, VIDEO_NAME, names)
    need = scored_frames_needed(spec)
    track_points = track_points_for(world, rect, outputs.n_tracks, seed, index, renderer.update, renderer.surface_hits)
    for attempt in range(MAX_DRAWS):
        points, smoke = draw(world, renderer, rect, n_keypoints, seed, index, attempt)
        if len(points) < n_keypoints:
            raise InputError(f"video {video_id}: found {len(points)} of {n_keypoints} keypoints on visible tissue in "
                             f"frame 0 (preset {spec.name}); try fewer --keypoints")
        if attempt:  # a redraw is first labelled on the ray casts alone, and rendered only if it can be scored
            alone = labels_only(world, renderer, VideoTruth(world, rect, points, smoke, None))
            if not scorable(keep(spec, alone, n_keypoints), need):
                continue
        truth = VideoTruth(world, rect, points, smoke, track_points)
        try:
            with atomic_folder(final) as folder:
                keypoints, tracks = _frames(world, renderer, rect, truth, endoscope(smoke), folder, outputs.with_dense,
                                            on_frames)
                keypoints = keep(spec, keypoints, n_keypoints)
                if not scorable(keypoints, need):
                    raise Unscorable
                write_truth(folder, video_id, keypoints, tracks, rig.calibration(), info)
            return
        except Unscorable:
            on_frames(-spec.video.n_frames)
    raise InputError(f"video {video_id}: no keypoint with an anchor and {need} clear frames after it in "
                     f"{MAX_DRAWS} draws (preset {spec.name}); try a longer video or a smaller truth.min_scored_fraction")


def _scene(spec: SceneSpec, seed: int, index: int, spp: int, variant: str):
    """Video `index`'s world, its rectification, the two ideal views and a renderer of them."""
    from synthsurg.render.renderer import MitsubaRenderer

    world = build_world(spec, seed, index)
    rig = world.rig
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    views = (ideal_view(rig.k_left, rig.d_left, rig.width_px, rig.height_px),
             ideal_view(rig.k_right, rig.d_right, rig.width_px, rig.height_px))
    return world, rect, views, MitsubaRenderer(world, views, spp, variant)


def draw(world: World, renderer, rect: Rectification, n_keypoints: int, seed: int, index: int, attempt: int
         ) -> tuple[list[MaterialPoint], int]:
    """Draw number `attempt` of a video: the candidates and reserves for its keypoints (pick_points) and its
    smoke's seed (leaves the renderer at frame 0)."""
    smoke = smoke_seed(seed, index, attempt)
    state = world.state(0)
    renderer.update(state)
    return pick_points(world, state, rect, renderer.first_hits, n_keypoints, seed, index, smoke, attempt,
                       anywhere=attempt >= NEAR_DRAWS), smoke


def keep(spec: SceneSpec, drawn: list[KeypointTruth], n_keypoints: int) -> list[KeypointTruth]:
    """The n_keypoints a video keeps of its drawn ones (draw's candidates and reserves), labelled."""
    return keep_followable(drawn, n_keypoints, scored_frames_needed(spec), spec.truth.draw_candidates)


def scorable(keypoints: list[KeypointTruth], need: int) -> bool:
    """Every keypoint has an anchor followed by `need` frames up to its last clear one."""
    return all(can_be_scored(kp, need) for kp in keypoints)


def labels_only(world: World, renderer, truth: VideoTruth) -> list[KeypointTruth]:
    """The finished keypoint truth of every frame, without rendering: the labels need only the ray casts
    (the renderer's geometry, not its images). Leaves the renderer at frame 0, where _frames starts."""
    for f in range(world.n_frames):
        state = world.state(f)
        renderer.update(state)
        truth.label(state, renderer.first_hits)
    renderer.update(world.state(0))
    return truth.finish()[0]


def drawn_labels(spec: SceneSpec, seed: int, index: int, n_keypoints: int = 1, variant: str = "auto"
                 ) -> list[KeypointTruth]:
    """The keypoints video `index` keeps and their truth, as render_video finds them, from the ray casts
    alone (no image rendered): for what a dataset's labels will be (its events, its statistics)."""
    world, rect, _, renderer = _scene(spec, seed, index, 1, variant)
    for attempt in range(MAX_DRAWS):
        points, smoke = draw(world, renderer, rect, n_keypoints, seed, index, attempt)
        if len(points) < n_keypoints:
            raise InputError(f"video {index}: found {len(points)} of {n_keypoints} keypoints on visible tissue in "
                             f"frame 0 (preset {spec.name})")
        keypoints = keep(spec, labels_only(world, renderer, VideoTruth(world, rect, points, smoke, None)), n_keypoints)
        if scorable(keypoints, scored_frames_needed(spec)):
            return keypoints
    raise InputError(f"video {index}: no scorable draw in {MAX_DRAWS} (preset {spec.name})")


def _frames(world: World, renderer, rect: Rectification, truth: VideoTruth, endoscope, folder: Path,
            with_dense: bool, on_frames: Callable[[int], None]) -> tuple[list[KeypointTruth], dict | None]:
    """Simulate, label and render every frame into the sinks; the finished truth."""
    from synthsurg.render.optics import next_exposure

    spec, rig, v = world.spec, world.rig, world.spec.video
    vertical = v.stack == "vertical"
    video = VideoSink(folder, (1 if vertical else 2) * rig.width_px, (2 if vertical else 1) * rig.height_px, v.fps_hz,
                      v.crf, v.x264_preset, endoscope)
    dense_sink = DenseSink(folder, dense_format.header(dense.focal_baseline(rect), v.n_frames, rig.width_px,
                                                       rig.height_px)) if with_dense else None
    all_faces = (world.tissue.faces, *(m.faces for m in world.tool_meshes))
    rays = tuple(dense.rectified_rays_camera(rect, view) for view in range(2)) if with_dense else ()
    exposure = spec.light.exposure
    earlier = following = previous = None
    state = world.state(0)  # the renderer is at frame 0
    with video, (dense_sink or nullcontext()):
        for f in range(v.n_frames):
            if f:
                state = following if following is not None else world.state(f)
                renderer.update(state)
            labels = truth.label(state, renderer.first_hits)
            if dense_sink:
                following = world.state(f + 1) if f + 1 < v.n_frames else None
                hits = tuple(dense.cast(state, view, rays[view], renderer.surface_hits) for view in range(2))
                dense_sink.put(f, dense.dense_frame(earlier, state, following, hits, all_faces, rect))
                earlier = state
            pair = render_frame(renderer, world, f, exposure, image_motion_px(labels, previous))
            video.put(f, pair)
            exposure = next_exposure(exposure, pair[0], spec.optics)
            previous = labels
            on_frames(1)
    return truth.finish()

