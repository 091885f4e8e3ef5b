"""One dataset: its jobs (one per video), resume, and the dataset files. The frame loop of one video is
synthsurg.stages.render_video. No maths here.

Output layout (SurgT, as the benchmarking tool reads it):
  OUT/config.yaml  OUT/spec.yaml (the spec used, per case)  OUT/run.json (the arguments)
  OUT/manifest.json (arguments, versions, sha256 of every file; written last: the dataset is complete)
  OUT/test/case_C/V/{video.mp4, info.yaml, calibration.yaml, gt_rectified_K.yaml, gt_exact_K.csv, events_K.json,
                     tracks.npz with --tracks N, dense.npz with --dense}
A video is rendered into a temporary OUT/test/case_C/.V.*.partial/ folder and renamed when complete, so a
rerun skips finished videos and redoes unfinished ones. The videos are rendered by an executor
(synthsurg.executors: in this process, or one Ray task each); a video that fails is reported and the others
go on, but the dataset files (config.yaml, manifest.json) are written only once every video is there.
One driver at a time per OUT: it holds OUT/.synthsurg.lock while it runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path


from synthsurg import __version__
from synthsurg.errors import InputError
from synthsurg.executors import Executor, LocalExecutor, Progress, VideoTask, is_driver_file
from synthsurg.executors.lock import OutputLock
from synthsurg.files import atomic_write_text, remove_stale, sha256_of
from synthsurg.format.gt_exact import read_exact
from synthsurg.format.rules import anchors, eao_window, subsequence_lengths
from synthsurg.format.surgt import config_to_yaml, dump_yaml, read_gt, read_info
from synthsurg.outputs import VideoOutputs
from synthsurg.spec import Plan, SceneSpec, load_plan, parse_override, spec_to_dict
from synthsurg.world.timeline import build_world

SUBSET = "test"


class VideosFailed(Exception):
    """Some videos failed for good (each already reported); those that finished are kept, and the dataset files
    are not written: a rerun of the same command renders the missing videos and completes the dataset."""

    def __init__(self, failures: list[tuple[str, str]], n_done: int, n: int):
        self.failures, self.n_done, self.n = failures, n_done, n
        super().__init__(f"{len(failures)} of {n} videos failed ({', '.join(label for label, _ in failures)})")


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
        exact = read_exact(csv)
        points.append(MaterialPoint(exact.face, exact.bary))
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
    n_min, n_max = eao_window(lengths) if lengths else (1, 1)
    if n_max <= n_min:  # one length (or none): mean +/- std is an empty window; use the whole curve instead
        n_min, n_max = 1, max(lengths, default=1)
    atomic_write_text(out / "config.yaml", config_to_yaml(
        str(out.resolve()), {SUBSET: {"N_min": n_min, "N_max": n_max, "anchors": anchor_map, "files": files}}))
    hashes = {str(p.relative_to(out)): sha256_of(p) for p in sorted(out.rglob("*"))
              if p.is_file() and p.name != "manifest.json" and not any(".partial" in part for part in p.parts)
              and not (p.parent == out and is_driver_file(p.name))}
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


# what a generated dataset holds at its top level: --overwrite removes these and nothing else
MADE_HERE = (SUBSET, "config.yaml", "spec.yaml", "run.json", "manifest.json")


def _read_run(out: Path) -> dict | None:
    """The arguments a synthsurg dataset in `out` was made with (its run.json), or None if it holds none."""
    try:
        run = json.loads((out / "run.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return run if isinstance(run, dict) and {"seed", "n", "specs"} <= run.keys() else None


def prepare_output(out: Path, run: dict, overwrite: bool) -> None:
    """Resume a dataset made with the same arguments; replace one made with others only with --overwrite,
    and then only what synthsurg made; refuse a folder that holds anything else."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(not is_driver_file(p.name) for p in out.iterdir()):  # the lock is not content
        before = _read_run(out)
        if before is None:
            raise InputError(f"{out}: not empty and not a synthsurg dataset (no run.json); left untouched: "
                             "choose an empty or new --out")
        if before != run:
            if not overwrite:
                raise InputError(f"{out}: holds a synthsurg dataset made with other arguments; pass --overwrite to "
                                 "replace it, or choose another --out")
            for name in MADE_HERE:
                p = out / name  # its temporaries go below, with those of a resumed dataset
                shutil.rmtree(p) if p.is_dir() else p.unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    for name in MADE_HERE:  # what a killed run left half-written of the dataset files
        remove_stale(out / name)
    atomic_write_text(out / "run.json", json.dumps(run, indent=1, sort_keys=True) + "\n")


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
    overrides.update(parse_override(text) for text in args.set)
    return load_plan(args.preset, overrides)


def generate(plan: Plan | SceneSpec, out: Path, n: int, seed: int, n_keypoints: int = 1, per_case: int = 4,
             variant: str = "auto", overwrite: bool = False, progress: bool = True, n_tracks: int = 0,
             with_dense: bool = False, executor: Executor | None = None) -> list[Job]:
    """Render n videos (per_case to a case) into out, resuming a run made with the same arguments.

    executor: how the videos are rendered (default: one after another in this process). A video that fails
    is reported and the others go on; then VideosFailed, after them, with what finished kept and no
    manifest.json. Another driver writing to out: InputError."""
    if isinstance(plan, SceneSpec):
        plan = Plan(plan.name, (plan,))
    for name, value in (("--n", n), ("--keypoints", n_keypoints), ("--videos-per-case", per_case)):
        if value < 1:
            raise InputError(f"{name} must be at least 1, got {value}")
    if n_tracks < 0:
        raise InputError(f"--tracks must be 0 or more, got {n_tracks}")
    executor = executor or LocalExecutor()
    out = Path(out)
    all_jobs = jobs(n, per_case)
    specs = {j.case: plan.spec_for_case(seed, j.case_index) for j in all_jobs}
    used = {case: spec_to_dict(s) for case, s in specs.items()}
    outputs = VideoOutputs(n_keypoints, variant, n_tracks, with_dense)
    run = {"seed": seed, "n": n, "keypoints": n_keypoints, "videos_per_case": per_case, "preset": plan.name,
           "tracks": n_tracks, "dense": with_dense, "specs": used}
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    with OutputLock(out):
        prepare_output(out, run, overwrite)
        atomic_write_text(out / "spec.yaml", dump_yaml(used))
        todo = [j for j in all_jobs if not j.folder(out).is_dir()]
        if todo:  # the dataset is complete once the manifest is written, and not before
            (out / "manifest.json").unlink(missing_ok=True)
            where = os.path.abspath(out)
            tasks = [VideoTask(f"{j.case}/{j.video}", f"{j.case}_{j.video}", os.path.join(where, SUBSET, j.case, j.video),
                               specs[j.case], seed, j.index, outputs) for j in todo]
            try:
                executor.start(variant)
                executor.check_output(out)
                with Progress(sum(t.n_frames for t in tasks), f"{len(todo)} of {n} videos", progress) as bar:
                    executor.run(tasks, bar)
            finally:
                executor.stop()
            if bar.failures:
                raise VideosFailed([(t.label, message) for t, message in bar.failures], n - len(bar.failures), n)
        write_dataset_files(out, plan, seed, all_jobs, run)
    return all_jobs


def executor_from_args(args: argparse.Namespace) -> Executor:
    """--executor local|ray and its options; Ray is imported only for ray."""
    ray_only = {"--ray-address": getattr(args, "ray_address", None), "--cpus-per-video": getattr(args, "cpus_per_video", None),
                "--gpus-per-video": getattr(args, "gpus_per_video", None), "--max-calls": getattr(args, "max_calls", None),
                "--max-retries": getattr(args, "max_retries", None)}
    name = getattr(args, "executor", "local")
    if name == "local":
        given = [flag for flag, value in ray_only.items() if value is not None]
        if given:
            raise InputError(f"{given[0]} needs --executor ray")
        return LocalExecutor()
    if name == "ray":
        from synthsurg.executors.ray_executor import RayExecutor

        return RayExecutor(args.ray_address, args.cpus_per_video, args.gpus_per_video, args.max_calls,
                           args.max_retries)
    raise InputError(f"--executor must be local or ray, got {name!r}")


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)  # unwinds: the video being written is removed, the lock released


def generate_from_args(args: argparse.Namespace) -> int:
    import signal
    import threading

    executor = executor_from_args(args)
    main_thread = threading.current_thread() is threading.main_thread()
    before = signal.signal(signal.SIGTERM, _exit_on_sigterm) if main_thread else None  # as Ray's driver does
    try:
        generate(plan_from_args(args), args.out, args.n, args.seed, args.keypoints, args.videos_per_case, args.variant,
                 args.overwrite, progress=not args.quiet, n_tracks=args.tracks, with_dense=args.dense,
                 executor=executor)
    except VideosFailed as e:
        print(f"error: {len(e.failures)} of {e.n} videos failed ({e.n_done} finished, kept in {args.out}); no "
              "manifest.json: the dataset is incomplete. Rerun the same command to render the missing videos",
              file=sys.stderr)
        return 1
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, before)
    print(f"wrote {args.n} videos to {args.out} (evaluate: python -m synthsurg evaluate {args.out})")
    return 0
