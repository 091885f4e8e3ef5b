"""Wires the stages for one dataset: spec -> world -> renderer -> truth -> writers. No maths here.

Output layout (SurgT, as the benchmarking tool reads it):
  OUT/config.yaml  OUT/spec.yaml (the spec used, per case)  OUT/manifest.json (arguments, versions, sha256)
  OUT/test/case_C/V/{video.mp4, info.yaml, calibration.yaml, gt_rectified_K.yaml, gt_exact_K.csv, events_K.json,
                     tracks.npz with --tracks N, dense.npz with --dense}
A video is rendered into OUT/test/case_C/.V.partial/ and renamed when complete, so a rerun skips
finished videos and redoes unfinished ones.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Callable


import numpy as np

from synthsurg import __version__
from synthsurg.errors import InputError
from synthsurg.files import NpzStream, atomic_write_text, sha256_of, write_npz
from synthsurg.rng import child_rng
from synthsurg.spec import Plan, SceneSpec, load_plan, spec_to_dict
from synthsurg.surgt import metrics
from synthsurg.surgt.format import VideoInfo, config_to_yaml, dump_yaml, gt_to_yaml, info_to_yaml, read_gt, \
    read_info, write_calibration
from synthsurg.surgt.rectify import stereo_rectify
from synthsurg.truth.anchors import anchors, subsequence_lengths
from synthsurg.truth import dense
from synthsurg.truth.events import annotation, frame_types
from synthsurg.truth.labels import KeypointFrame, choose_keypoints, label_frame, mark_difficult, short_gaps
from synthsurg.truth.tracks import sample_track_points, track_frame, tracks_arrays
from synthsurg.video import BackgroundWriter, StereoVideoWriter
from synthsurg.world.rig import ideal_view
from synthsurg.world.timeline import build_world

SUBSET = "test"
EXACT_HEADER = ("frame,visible,difficult,reasons,u_left_px,v_left_px,u_right_px,v_right_px,"
                "x_rect_mm,y_rect_mm,z_rect_mm")


@dataclass(frozen=True)
class Job:
    index: int
    case_index: int
    case: str
    video: str

    def folder(self, out: Path) -> Path:
        return out / SUBSET / self.case / self.video


def jobs(n: int, per_case: int) -> list[Job]:
    return [Job(i, i // per_case, f"case_{i // per_case + 1}", str(i % per_case + 1)) for i in range(n)]


def exact_csv(frames: list[KeypointFrame], k: int, point) -> str:
    """Exact truth of keypoint k: rectified pixels (OpenCV: pixel i's centre at i), mm in the
    rectified left camera frame (the frame Q reconstructs), reasons for not-visible/difficult."""
    lines = [f"# synthsurg exact ground truth, keypoint {k}: tissue face {point.face}, barycentric "
             f"{' '.join(repr(b) for b in point.bary)}", EXACT_HEADER]
    for i, f in enumerate(frames):
        lines.append(",".join([str(i), str(int(f.visible)), str(int(f.difficult)), f.reasons,
                               *(repr(x) for x in (*f.uv_left, *f.uv_right, *f.point_rect_mm))]))
    return "\n".join(lines) + "\n"


def image_motion_px(labels: list[KeypointFrame], previous: list[KeypointFrame] | None) -> float:
    """Largest keypoint displacement in the rectified left view since the last frame."""
    if previous is None:
        return 0.0
    return max((float(np.hypot(a.uv_left[0] - b.uv_left[0], a.uv_left[1] - b.uv_left[1]))
                for a, b in zip(labels, previous)), default=0.0)


def render_frame(renderer, world, f: int, exposure: float, motion_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The frame's stereo pair; where motion is fast, the mean of sub-frames spread over the exposure.

    Leaves the renderer at a sub-frame's state: call it after the frame's ray casts."""
    o = world.spec.optics
    if not (o.motion_blur_px and motion_px > o.motion_blur_px):
        return renderer.render_srgb8(f, exposure)
    n = o.motion_blur_subframes
    total = None
    for j in range(n):
        renderer.update(world.state(f, ((j + 0.5) / n - 0.5) * o.shutter))
        pair = renderer.render_srgb8(f * 32 + j, exposure)
        total = [p.astype(np.float32) for p in pair] if total is None else [t + p for t, p in zip(total, pair)]
    return tuple((t / n + 0.5).astype(np.uint8) for t in total)  # type: ignore[return-value]


def frame_event_types(state, points, faces, labels: list[KeypointFrame], spec: SceneSpec) -> list[set]:
    """Event types of each keypoint in this frame (see truth.events), from the simulation."""
    from synthsurg.truth.keypoints import positions

    x = positions(points, faces, state.tissue_mm)
    return [frame_types(kf.reasons, any(np.hypot(x[k, 0] - cx, x[k, 1] - cy) < 2 * spec.motion.push_radius_mm
                                        for cx, cy, _ in state.contacts))
            for k, kf in enumerate(labels)]


def image_difficulty(labels: list[KeypointFrame], points, world, t_s: float, smoke_seed: int) -> list[KeypointFrame]:
    """Difficulty from what the image formation hides, on top of the geometry's: visible keypoints behind
    haze denser than truth.difficult_smoke (reason smoke), or under blood thicker than truth.difficult_blood
    (reason blood)."""
    from synthsurg.render.optics import smoke_density
    from synthsurg.truth.keypoints import positions

    spec, w, h = world.spec, world.rig.width_px, world.rig.height_px
    if spec.optics.smoke:
        haze = [spec.optics.smoke * float(smoke_density(kf.uv_left[0] / w, kf.uv_left[1] / h, t_s,
                                                        np.random.default_rng(smoke_seed))) for kf in labels]
        labels = mark_difficult(labels, [x > spec.truth.difficult_smoke for x in haze], "smoke")
    if world.blood is not None:
        rest = positions(points, world.tissue.faces, world.tissue.vertices_mm)
        labels = mark_difficult(labels, world.blood.at(rest[:, 0], rest[:, 1], t_s) > spec.truth.difficult_blood, "blood")
    return labels


def render_video(spec: SceneSpec, seed: int, job: Job, out: Path, n_keypoints: int, variant: str,
                 on_frame: Callable[[], None] = lambda: None, n_tracks: int = 0, with_dense: bool = False) -> None:
    """Render one video and write its SurgT folder atomically (a .partial folder, renamed at the end)."""
    from synthsurg.render.optics import Endoscope, next_exposure
    from synthsurg.render.renderer import MitsubaRenderer

    world = build_world(spec, seed, job.index)
    rig, v = world.rig, spec.video
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    views = (ideal_view(rig.k_left, rig.d_left, rig.width_px, rig.height_px),
             ideal_view(rig.k_right, rig.d_right, rig.width_px, rig.height_px))
    renderer = MitsubaRenderer(world, views, v.spp, variant)
    final = job.folder(out)
    tmp = final.with_name(f".{final.name}.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    faces = world.tissue.faces
    state = world.state(0)
    renderer.update(state)
    smoke_seed = int(child_rng(seed, "video", job.index, "smoke").integers(2 ** 31))
    def keypoints(more_difficulty):
        return choose_keypoints(state, faces, world.tissue.uv, world.texture, rect, rig.width_px, rig.height_px,
                                spec.truth, renderer.first_hits, n_keypoints,
                                child_rng(seed, "video", job.index, "keypoints"),
                                near_mm=world.target_mm if world.passes else None, more_difficulty=more_difficulty)

    # clear of smoke and blood in frame 0 (so an anchor is there), unless they cover all the candidates
    points = keypoints(lambda labels, cands: image_difficulty(labels, cands, world, state.t_s, smoke_seed))
    if len(points) < n_keypoints:
        points = keypoints(lambda labels, cands: labels)
    if len(points) < n_keypoints:
        raise InputError(f"video {job.case}/{job.video}: found {len(points)} of {n_keypoints} keypoints on visible "
                         f"tissue in frame 0 (preset {spec.name}); try fewer --keypoints")
    truth: list[list[KeypointFrame]] = [[] for _ in points]
    previous = None
    endoscope = Endoscope(spec.optics, views, v.stack, rig.width_px, rig.height_px, v.fps_hz,
                          lambda f: child_rng(seed, "video", job.index, "noise", f), smoke_seed)
    writer = StereoVideoWriter(tmp / "video.mp4", (1 if v.stack == "vertical" else 2) * rig.width_px,
                               (2 if v.stack == "vertical" else 1) * rig.height_px, v.fps_hz, crf=v.crf,
                               preset=v.x264_preset, channels="rgb")
    exposure = spec.light.exposure
    event_types: list[list[set[str]]] = [[] for _ in points]
    track_points = sample_track_points(state, faces, rect, rig.width_px, rig.height_px, n_tracks,
                                       child_rng(seed, "video", job.index, "tracks")) if n_tracks else []
    track_frames = []
    dense_out = BackgroundWriter(NpzStream(tmp / "dense.npz")) if with_dense else None  # deflate on its own thread
    all_faces = (faces, *(m.faces for m in world.tool_meshes))
    rays = tuple(dense.rectified_rays_camera(rect, view) for view in range(2)) if with_dense else ()
    earlier = following = None
    with BackgroundWriter(writer, endoscope) as background:
        for f in range(v.n_frames):
            if f:
                state = following if following is not None else world.state(f)
                renderer.update(state)
            labels = image_difficulty(label_frame(state, points, faces, rect, rig.width_px, rig.height_px, spec.truth,
                                                  renderer.first_hits, previous), points, world, state.t_s, smoke_seed)
            if dense_out:
                following = world.state(f + 1) if f + 1 < v.n_frames else None
                hits = tuple(dense.cast(state, view, rays[view], renderer.surface_hits) for view in range(2))
                dense_out.put({f"{name}_{f:06d}": array for name, array in
                               dense.dense_frame(earlier, state, following, hits, all_faces, rect).items()})
                earlier = state
            pair = render_frame(renderer, world, f, exposure, image_motion_px(labels, previous))
            background.put((f, pair))
            exposure = next_exposure(exposure, pair[0], spec.optics)
            for k, kf in enumerate(labels):
                truth[k].append(kf)
            for k, types in enumerate(frame_event_types(state, points, faces, labels, spec)):
                event_types[k].append(types)
            if track_points:
                track_frames.append(track_frame(state, track_points, faces, rect, rig.width_px, rig.height_px,
                                                renderer.first_hits, spec.truth.occlusion_tolerance_mm))
            previous = labels
            on_frame()
    for frames in truth:  # the events stay per frame, as simulated
        for f in short_gaps(frames, spec.truth.span_gap_frames):
            frames[f] = mark_difficult([frames[f]], [True], "span")[0]
    names = tuple(f"gt_rectified_{k}.yaml" for k in range(len(points)))
    for k, (name, frames) in enumerate(zip(names, truth)):
        atomic_write_text(tmp / name, gt_to_yaml([kf.gt() for kf in frames]))
        atomic_write_text(tmp / f"gt_exact_{k}.csv", exact_csv(frames, k, points[k]))
    for k, frames in enumerate(truth):
        a = anchors([kf.gt() for kf in frames], rig.width_px, rig.height_px, spec.truth.anchor_spacing_frames)
        atomic_write_text(tmp / f"events_{k}.json", json.dumps(annotation(f"{job.case}_{job.video}", a, event_types[k]),
                                                               indent=1) + "\n")
    if track_points:
        write_npz(tmp / "tracks.npz", tracks_arrays(track_frames, track_points))
    if dense_out:
        dense_out.put({"focal_baseline_px_mm": np.array(dense.focal_baseline(rect)), "n_frames": np.array(v.n_frames),
                       "width_px": np.array(rig.width_px), "height_px": np.array(rig.height_px)})
        dense_out.close()
    write_calibration(tmp / "calibration.yaml", rig.calibration())
    atomic_write_text(tmp / "info.yaml", info_to_yaml(VideoInfo(v.stack, rig.width_px, rig.height_px, "video.mp4", names)))
    if final.exists():
        shutil.rmtree(final)
    tmp.rename(final)


def world_of(out: Path, case: str, video: str):
    """Rebuild the world of a generated video from OUT/run.json (same seed, same spec: same world),
    and its keypoints from the gt_exact_K.csv headers."""
    from synthsurg.spec import spec_from_dict
    from synthsurg.truth.keypoints import MaterialPoint

    run = json.loads((out / "run.json").read_text())
    spec = spec_from_dict(run["specs"][case], str(out / "run.json"))
    index = (int(case.split("_")[1]) - 1) * run["videos_per_case"] + int(video) - 1
    points = []
    for csv in sorted((out / SUBSET / case / video).glob("gt_exact_*.csv")):
        words = csv.read_text().split("\n", 1)[0].replace(",", "").split()
        points.append(MaterialPoint(int(words[words.index("face") + 1]), tuple(float(x) for x in words[-3:])))
    return build_world(spec, run["seed"], index), points


def write_dataset_files(out: Path, plan: Plan, seed: int, all_jobs: list[Job], run: dict) -> None:
    """config.yaml (anchors and the EAO window from the GT files) and manifest.json, written last."""
    anchor_map: dict = {}
    files: dict = {}
    lengths: list[int] = []
    for job in all_jobs:
        folder = job.folder(out)
        info = read_info(folder / "info.yaml")
        kp_anchors = []
        for name in info.name_ground_truth:
            gt = read_gt(folder / name)
            spacing = plan.spec_for_case(seed, job.case_index).truth.anchor_spacing_frames
            a = anchors(gt, info.width_px, info.height_px, spacing)
            lengths += subsequence_lengths(gt, a)
            kp_anchors.append(a)
        anchor_map.setdefault(job.case, {})[job.video] = kp_anchors
        files.setdefault(job.case, {})[job.video] = ["info.yaml", "calibration.yaml", "video.mp4",
                                                     *info.name_ground_truth]
    n_min, n_max = metrics.eao_window(lengths) if lengths else (1, 1)
    if n_max <= n_min:  # one length (or none): mean +/- std is an empty window; use the whole curve instead
        n_min, n_max = 1, max(lengths, default=1)
    atomic_write_text(out / "config.yaml", config_to_yaml(
        str(out.resolve()), {SUBSET: {"N_min": n_min, "N_max": n_max, "anchors": anchor_map, "files": files}}))
    hashes = {str(p.relative_to(out)): sha256_of(p) for p in sorted(out.rglob("*"))
              if p.is_file() and p.name != "manifest.json" and not any(part.endswith(".partial") for part in p.parts)}
    packages = {}
    for name in ("numpy", "mitsuba", "drjit", "opencv-contrib-python-headless", "av", "trimesh", "PyYAML"):
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    manifest = {"synthsurg": __version__, "python": platform.python_version(), "packages": packages,
                "run": run, "eao_window": [n_min, n_max],
                "videos": [{"index": j.index, "case": j.case, "video": j.video,
                            "preset": plan.spec_for_case(seed, j.case_index).name,
                            "seed": f"SeedSequence([{seed}, crc32('video'), {j.index}, crc32(part)])"}
                           for j in all_jobs],
                "files": hashes}
    atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")


def prepare_output(out: Path, run: dict, overwrite: bool) -> None:
    """Never overwrite a dataset without --overwrite; resume one made with the same arguments."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    run_file = out / "run.json"
    if out.is_dir() and any(out.iterdir()):
        same = run_file.is_file() and json.loads(run_file.read_text()) == run
        if overwrite:
            shutil.rmtree(out)
        elif not same:
            raise InputError(f"{out}: already holds a dataset made with other arguments (or other files); "
                             "pass --overwrite to replace it, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run_file, json.dumps(run, indent=1, sort_keys=True) + "\n")


def parse_resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--resolution must be WxH (e.g. 480x270), got {text!r}") from None
    return w, h


def plan_from_args(args: argparse.Namespace) -> Plan:
    overrides = {}
    if args.frames is not None:
        overrides["video.n_frames"] = args.frames
    if args.fps is not None:
        overrides["video.fps_hz"] = args.fps
    if args.spp is not None:
        overrides["video.spp"] = args.spp
    if args.resolution is not None:
        overrides["video.width_px"], overrides["video.height_px"] = parse_resolution(args.resolution)
    return load_plan(args.preset, overrides)


def generate(plan: Plan | SceneSpec, out: Path, n: int, seed: int, n_keypoints: int = 1, per_case: int = 4,
             variant: str = "auto", overwrite: bool = False, progress: bool = True, n_tracks: int = 0,
             with_dense: bool = False) -> list[Job]:
    """Render n videos (per_case to a case) into out, resuming a run made with the same arguments."""
    from tqdm import tqdm

    if isinstance(plan, SceneSpec):
        plan = Plan(plan.name, (plan,))
    for name, value in (("--n", n), ("--keypoints", n_keypoints), ("--videos-per-case", per_case)):
        if value < 1:
            raise InputError(f"{name} must be at least 1, got {value}")
    if n_tracks < 0:
        raise InputError(f"--tracks must be 0 or more, got {n_tracks}")
    all_jobs = jobs(n, per_case)
    specs = {j.case: plan.spec_for_case(seed, j.case_index) for j in all_jobs}
    used = {case: spec_to_dict(s) for case, s in specs.items()}
    run = {"seed": seed, "n": n, "keypoints": n_keypoints, "videos_per_case": per_case, "preset": plan.name,
           "tracks": n_tracks, "dense": with_dense, "specs": used}
    prepare_output(out, run, overwrite)
    atomic_write_text(out / "spec.yaml", dump_yaml(used))
    todo = [j for j in all_jobs if not j.folder(out).is_dir()]
    with tqdm(total=sum(specs[j.case].video.n_frames for j in todo), unit="frame", disable=not progress,
              file=sys.stderr, desc=f"{len(todo)} of {n} videos") as bar:
        for job in todo:
            bar.set_postfix_str(f"{job.case}/{job.video} {specs[job.case].name}")
            render_video(specs[job.case], seed, job, out, n_keypoints, variant, on_frame=bar.update, n_tracks=n_tracks,
                         with_dense=with_dense)
    write_dataset_files(out, plan, seed, all_jobs, run)
    return all_jobs


def generate_from_args(args: argparse.Namespace) -> int:
    generate(plan_from_args(args), args.out, args.n, args.seed, args.keypoints, args.videos_per_case, args.variant,
             args.overwrite, progress=not args.quiet, n_tracks=args.tracks, with_dense=args.dense)
    print(f"wrote {args.n} videos to {args.out} (evaluate: python -m synthsurg evaluate {args.out})")
    return 0
