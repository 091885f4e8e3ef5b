"""GPU check, one run on a GPU machine (under 10 minutes with the defaults): Mitsuba's cuda_ad_rgb against
llvm_ad_rgb on the same machine, same videos.

    python benchmarks/gpu_check.py [--resolutions 640x512 1280x1024] [--frames 20] [--preset default]
                                   [--truth-resolution 640x512] [--keypoints 2] [--tracks 256] [--no-dense]
                                   [--compare-variant cuda_ad_rgb] [--seed 0] [--budget 540] [--out DIR]

Prints, per resolution, stereo frames/s of the CPU (llvm_ad_rgb) and of the GPU (cuda_ad_rgb): the whole
pipeline after its first frame (labels, ray casts, image formation and x264 included), render_frame alone, and
the first frame and the scene build apart (kernel compilation, scene load). Then one more video per variant at
--truth-resolution with point tracks and dense maps, and for every pair of videos: whether the ground-truth
files (gt_rectified_K.yaml, gt_exact_K.csv, events_K.json, tracks.npz, dense.npz, calibration.yaml, info.yaml)
of the GPU run match the CPU run's byte for byte, and where they differ the frames and fields, with the likely
reason: keypoint positions come from the float64 simulation and must match exactly (as do calibration and
info); visibility comes from ray casts in float32, whose hits may differ between Embree (CPU; the pip wheels
have MI_ENABLE_EMBREE) and OptiX (GPU) at silhouette edges, and the tracks' and dense maps' surface points
are ray hits too. And the rendered pixels' difference to the CPU render (decoded frames: mean |diff|, % equal,
max).

Each video is rendered by synthsurg.pipeline.generate (n=1) in a child process of its own, so a CUDA failure
cannot take the CPU half with it and each variant starts as a fresh `python generate.py` does. The synthsurg
of this checkout is used (its root goes first on sys.path). Order: the first resolution, the truth video, the
other resolutions, each CPU then GPU; a video that would start after --budget seconds (default 540) is skipped.

Without a working CUDA device (no libcuda.so.1, no libnvoptix.so.1, or Mitsuba's cuda_ad_rgb failing on a
tiny scene), it says "no CUDA: GPU part skipped" with the reason, runs the CPU half, and exits 3.
--compare-variant llvm_ad_rgb renders the "GPU" half with llvm_ad_rgb instead: a self-check of this script on
any machine (the files must then match byte for byte; pixels may differ by a rare one-level flip).

Exit status: 0 every GT file compared matches; 1 a difference in what comes from the float64 simulation (a
bug), a video failed to render, or nothing was compared; 3 no CUDA (the CPU half ran); 4 differences only in
ray-cast results (visibility, occlusion, the tracks' and dense maps' hits). Run it from the checkout's root:
`PYTHONPATH=$PWD python benchmarks/gpu_check.py`.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's synthsurg, whatever else is installed (also in the children below)
CPU = "llvm_ad_rgb"
GPU = "cuda_ad_rgb"
GT_FILES = ("gt_rectified_{k}.yaml", "gt_exact_{k}.csv", "events_{k}.json", "tracks.npz", "dense.npz",
            "calibration.yaml", "info.yaml")
# reasons that come from ray casts (float32, the renderer's intersector); span is derived from the labelled frames
RAY_REASONS = {"occluded_tool", "occluded_tissue", "hidden_tool", "hidden_tissue", "span"}
SIMULATION, RAY_CAST = "simulation", "ray cast"
EXIT_SIMULATION, EXIT_NO_CUDA, EXIT_RAY_CAST = 1, 3, 4


# --- the child processes ---
def probe_cuda(variant: str) -> dict:
    """Runs in a child: can Mitsuba render a tiny scene with `variant`? The libraries it needs, the device."""
    info: dict = {"ok": False, "libs": {}}
    for lib in ("libcuda.so.1", "libnvoptix.so.1"):
        try:
            ctypes.CDLL(lib)
            info["libs"][lib] = "found"
        except OSError as e:
            info["libs"][lib] = f"not loadable ({e})"
    try:
        from synthsurg.render.mitsuba_env import import_mitsuba

        mi = import_mitsuba(variant)
        scene = mi.load_dict({"type": "scene", "integrator": {"type": "direct"},
                              "light": {"type": "point", "position": [0, 0, -2],
                                        "intensity": {"type": "rgb", "value": 5}},
                              "sphere": {"type": "sphere"},
                              "sensor": {"type": "perspective", "to_world": mi.ScalarTransform4f().look_at(
                                  origin=[0, 0, -4], target=[0, 0, 0], up=[0, 1, 0]),
                                  "film": {"type": "hdrfilm", "width": 16, "height": 16}}})
        img = np.array(mi.render(scene, spp=4))
        info["ok"] = bool(np.isfinite(img).all() and img.max() > 0)
        info["error"] = None if info["ok"] else "a tiny test render came out black or not finite"
    except Exception as e:  # an InputError (variant unusable) or drjit's own (no device, OptiX missing)
        info["error"] = f"{type(e).__name__}: {str(e).strip().splitlines()[0] if str(e).strip() else ''}"
    try:
        smi = subprocess.run(["nvidia-smi", "--query-gpu=name,driver_version,memory.total", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=20)
        info["device"] = smi.stdout.strip() or smi.stderr.strip()
    except (OSError, subprocess.SubprocessError) as e:
        info["device"] = f"nvidia-smi: {e}"
    return info


def render_child(args) -> dict:
    """Runs in a child: one video with generate(); its timings (frames/s after the first frame, etc.)."""
    from synthsurg import stages
    from synthsurg.pipeline import generate
    from synthsurg.render.renderer import MitsubaRenderer
    from synthsurg.spec import load_plan
    from synthsurg.writers import VideoSink

    times: dict = {"scene_s": 0.0, "render_s": [], "frame_done": [], "attempts": 0}

    def timed(owner, name, on_time):
        f = getattr(owner, name)

        def wrapper(*a, **kw):
            t = time.perf_counter()
            try:
                return f(*a, **kw)
            finally:
                on_time(time.perf_counter() - t)
        setattr(owner, name, wrapper)

    def new_attempt(_):
        times["attempts"] += 1

    frames = stages._frames

    def frames_fresh(*a, **kw):  # a keypoint redraw starts the frames again: time the last attempt
        times["render_s"], times["frame_done"] = [], []
        new_attempt(None)
        return frames(*a, **kw)

    stages._frames = frames_fresh
    timed(MitsubaRenderer, "__init__", lambda dt: times.__setitem__("scene_s", times["scene_s"] + dt))
    timed(stages, "render_frame", lambda dt: times["render_s"].append(dt))
    put = VideoSink.put

    def put_noted(self, f, pair):
        put(self, f, pair)
        times["frame_done"].append(time.perf_counter())

    VideoSink.put = put_noted
    w, h = (int(x) for x in args._resolution.lower().split("x"))
    plan = load_plan(args.preset, {"video.width_px": w, "video.height_px": h, "video.n_frames": args.frames + 1})
    t = time.perf_counter()
    generate(plan, Path(args._out), n=1, seed=args.seed, n_keypoints=args.keypoints, per_case=1,
             variant=args._variant, progress=False, n_tracks=args._tracks, with_dense=args._dense)
    wall = time.perf_counter() - t
    done, render = times["frame_done"], times["render_s"]
    n = len(done) - 1  # frames after the first
    return {"variant": args._variant, "resolution": args._resolution, "preset": plan.spec_for_case(args.seed, 0).name,
            "wall_s": wall, "scene_s": times["scene_s"], "first_frame_render_s": render[0],
            "pipeline_fps": n / (done[-1] - done[0]), "render_fps": n / sum(render[1:]), "frames": len(done),
            "attempts": times["attempts"], "tracks": args._tracks, "dense": args._dense,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_child(flags: list[str], timeout_s: float) -> tuple[dict | None, str]:
    """This script in a child process with `flags`; its JSON (last stdout line) or None, and its stderr's tail."""
    cmd = [sys.executable, os.path.abspath(__file__), *flags]
    if timeout_s <= 0:
        return None, "skipped: --budget spent"
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {timeout_s:.0f} s"
    lines = done.stdout.strip().splitlines()
    tail = "\n".join(done.stderr.strip().splitlines()[-6:])
    if done.returncode != 0 or not lines:
        return None, f"exit {done.returncode}: {tail}"
    return json.loads(lines[-1]), tail


# --- comparing two video folders ---
class Findings:
    """What differs between the CPU and the GPU video, each with its class (simulation / ray cast) and reason."""

    def __init__(self):
        self.items: list[tuple[str, str, str]] = []  # (file, kind, text)

    def add(self, file: str, kind: str, text: str) -> None:
        self.items.append((file, kind, text))

    def kinds(self) -> set[str]:
        return {k for _, k, _ in self.items}


def frames_text(frames, limit: int = 12) -> str:
    frames = list(frames)
    shown = ", ".join(str(f) for f in frames[:limit])
    return shown + (f", ... ({len(frames)} frames)" if len(frames) > limit else "")


def compare_exact(a: Path, b: Path, name: str, out: Findings) -> None:
    from synthsurg.format.gt_exact import read_exact

    x, y = read_exact(a), read_exact(b)
    if (x.face, x.bary) != (y.face, y.bary):
        out.add(name, RAY_CAST, f"another keypoint was drawn (face {x.face} {x.bary} vs {y.face} {y.bary}): the "
                "candidates' visibility in frame 0 comes from float32 ray casts (pick_points), or a visibility "
                "difference changed which drawn keypoint was kept (keep_followable) or led to a redraw; every frame "
                "then differs")
        return
    if len(x.visible) != len(y.visible):
        out.add(name, SIMULATION, f"{len(x.visible)} vs {len(y.visible)} frames")
        return
    for field, p, q in (("uv_left", x.uv_left, y.uv_left), ("uv_right", x.uv_right, y.uv_right),
                        ("point_rect_mm", x.point_rect_mm, y.point_rect_mm)):
        bad = np.flatnonzero(~np.all(p == q, axis=1))
        if len(bad):
            out.add(name, SIMULATION, f"{field} differs in frames {frames_text(bad)} (max {np.abs(p - q).max():.3g}): "
                    "positions come from the float64 simulation of the same material point and must match exactly")
    ray_frames, sim_frames = [], []
    for f in range(len(x.visible)):
        ra, rb = set(filter(None, x.reasons[f].split("+"))), set(filter(None, y.reasons[f].split("+")))
        if (x.visible[f], x.difficult[f], ra) == (y.visible[f], y.difficult[f], rb):
            continue
        text = (f"{f}: visible {int(x.visible[f])}->{int(y.visible[f])}, difficult {int(x.difficult[f])}->"
                f"{int(y.difficult[f])}, reasons {'+'.join(sorted(ra)) or '-'} -> {'+'.join(sorted(rb)) or '-'}")
        # smoke/blood/highlight mark only visible keypoints: they follow a visibility flip
        if (ra ^ rb) - RAY_REASONS and x.visible[f] == y.visible[f]:
            sim_frames.append(text)
        else:
            ray_frames.append(text)
    if ray_frames:
        out.add(name, RAY_CAST, f"visible/difficult/reasons differ in {len(ray_frames)} frames "
                f"({'; '.join(ray_frames[:8])}"
                f"{'; ...' if len(ray_frames) > 8 else ''}): occlusion is a float32 ray cast, whose hit may differ "
                "at a silhouette edge (within the occlusion tolerance)")
    if sim_frames:
        out.add(name, SIMULATION, f"reasons from the simulation (out_of_view, back_facing, motion, highlight, smoke, "
                f"blood) differ with visibility equal in {len(sim_frames)} frames ({'; '.join(sim_frames[:8])}): "
                "these must match")


def compare_gt(a: Path, b: Path, name: str, out: Findings) -> None:
    from synthsurg.format.surgt import read_gt

    x, y = read_gt(a), read_gt(b)
    if len(x) != len(y):
        out.add(name, SIMULATION, f"{len(x)} vs {len(y)} frames")
        return
    flags = [f for f, (p, q) in enumerate(zip(x, y)) if (p.visible, p.difficult) != (q.visible, q.difficult)]
    boxes = [f for f, (p, q) in enumerate(zip(x, y)) if p.visible and q.visible and
             (p.box_left, p.box_right) != (q.box_left, q.box_right)]
    if flags:
        out.add(name, RAY_CAST, f"visible/difficult differ in frames {frames_text(flags)} (boxes are null where not "
                "visible): follows gt_exact's visibility, a float32 ray cast")
    if boxes:
        out.add(name, SIMULATION, f"boxes differ in frames {frames_text(boxes)} where both are visible: boxes come "
                "from the simulated positions and must match")


def compare_events(a: Path, b: Path, name: str, out: Findings) -> None:
    from synthsurg.format.events import read_events

    x, y = read_events(a), read_events(b)
    if x.get("anchors") != y.get("anchors"):
        out.add(name, RAY_CAST, f"anchors {x.get('anchors')} vs {y.get('anchors')}: anchors follow the visible, "
                "not difficult frames (ray casts)")
    ex = {(e["type"], e["start_frame"], e["end_frame"]) for e in x.get("events", [])}
    ey = {(e["type"], e["start_frame"], e["end_frame"]) for e in y.get("events", [])}
    if ex != ey:
        kinds = {t for t, _, _ in ex ^ ey}
        kind = RAY_CAST if kinds <= {"i_o", "o_o", "o", "s"} else SIMULATION
        out.add(name, kind, f"events only on the CPU {sorted(ex - ey)}, only on the GPU {sorted(ey - ex)}: "
                + ("occlusion events (i_o, o_o) and those marked only on visible frames follow the ray casts"
                   if kind == RAY_CAST else "o_f, f and d come from the simulation and must match"))


def compare_tracks(a: Path, b: Path, out: Findings) -> None:
    from synthsurg.format.tracks import read_tracks

    x, y = read_tracks(a.parent), read_tracks(b.parent)
    if x["shape"].shape != y["shape"].shape:
        out.add("tracks.npz", RAY_CAST, f"{len(x['shape'])} vs {len(y['shape'])} tracks")
        return
    same_point = (x["shape"] == y["shape"]) & (x["face"] == y["face"])
    bary = np.abs(x["bary"] - y["bary"]).max(axis=1)
    if not same_point.all():
        out.add("tracks.npz", RAY_CAST, f"{(~same_point).sum()} of {len(same_point)} tracks sit on another surface or "
                "triangle: each is the first hit of a ray through a random pixel (float32 intersection; an edge "
                "between triangles)")
    moved = same_point & (bary > 0)
    if moved.any():
        out.add("tracks.npz", RAY_CAST, f"{moved.sum()} tracks on the same triangle have other barycentric "
                f"coordinates (max {bary[moved].max():.2g}): the ray hit's (u, v) is float32 and the intersectors "
                "differ in their last bits")
    exact = same_point & (bary == 0)
    for field in ("points_left", "points_right", "depth_mm"):
        p, q = x[field][exact], y[field][exact]
        bad = ~((p == q) | (np.isnan(p) & np.isnan(q)))
        if bad.any():
            out.add("tracks.npz", SIMULATION, f"{field} of tracks with identical material points differs "
                    f"({bad.sum()} values): simulated positions must match")
        d = np.abs(x[field][~exact] - y[field][~exact])
        if np.isfinite(d).any() and np.nanmax(d) > 0:
            out.add("tracks.npz", RAY_CAST, f"{field} of the {(~exact).sum()} tracks whose hit differs: max difference "
                    f"{np.nanmax(d):.3g} over the video")
    for field in ("occluded_left", "occluded_right"):
        bad = x[field] != y[field]
        if bad.any():
            frames = sorted(set(np.nonzero(bad)[1].tolist()))
            out.add("tracks.npz", RAY_CAST, f"{field} differs in {bad.sum()} of {bad.size} (track, frame) entries, "
                    f"{bad.any(axis=1).sum()} tracks, frames {frames_text(frames)}: occlusion is a float32 ray cast")


def compare_dense(a: Path, b: Path, out: Findings) -> None:
    from synthsurg.format.dense import FRAME_ARRAYS, DenseReader

    with DenseReader(a.parent) as x, DenseReader(b.parent) as y:
        if (len(x), x.focal_baseline_px_mm) != (len(y), y.focal_baseline_px_mm):
            out.add("dense.npz", SIMULATION, f"header differs: {len(x)} vs {len(y)} frames, f*B "
                    f"{x.focal_baseline_px_mm} vs {y.focal_baseline_px_mm}")
            return
        stats = {name: [0, 0, 0.0, []] for name in FRAME_ARRAYS}  # differing, of, max |diff| where both finite, frames
        for f in range(len(x)):
            p, q = x[f], y[f]
            for name in FRAME_ARRAYS:
                u, v = getattr(p, name), getattr(q, name)
                if u.dtype.kind == "f":
                    differ = ~((u == v) | (np.isnan(u) & np.isnan(v)))
                    both = np.isfinite(u) & np.isfinite(v)
                    if (differ & both).any():
                        stats[name][2] = max(stats[name][2], float(np.abs(u - v)[both].max()))
                else:
                    differ = u != v
                stats[name][0] += int(differ.sum())
                stats[name][1] += differ.size
                if differ.any():
                    stats[name][3].append(f)
        for name, (bad, total, worst, frames) in stats.items():
            if bad:
                what = (f"max |diff| {worst:.3g} where both are finite" if name[0] != "s" else "another shape hit")
                out.add("dense.npz", RAY_CAST, f"{name}: {bad} of {total} values differ ({100 * bad / total:.3f}%; "
                        f"{what}), frames {frames_text(frames)}: each pixel is a float32 ray hit (another triangle "
                        "or shape at edges, the hit's (u, v) in its last bits elsewhere)")


def compare_video(a: Path, b: Path) -> dict:
    """Decoded frames of two videos: mean |diff|, % of equal values, max, frame counts."""
    from synthsurg.format.video import read_frames

    n = equal = 0
    total = 0.0
    worst = 0
    frames = [0, 0]
    for fa, fb in zip(read_frames(a), read_frames(b)):
        d = np.abs(fa.astype(np.int16) - fb.astype(np.int16))
        n += d.size
        equal += int((d == 0).sum())
        total += float(d.sum())
        worst = max(worst, int(d.max()))
        frames[0] += 1
    frames[1] = sum(1 for _ in read_frames(b))
    return {"mean_abs": total / max(n, 1), "equal_pct": 100 * equal / max(n, 1), "max": worst, "frames": frames}


def compare_folders(a: Path, b: Path) -> tuple[dict, Findings]:
    """Every GT file of video folders a (CPU) and b (GPU): byte-identical or not, and what differs."""
    out = Findings()
    identical = {}
    names = sorted({p.name for p in (*a.iterdir(), *b.iterdir())} - {"video.mp4"})
    for name in names:
        pa, pb = a / name, b / name
        if not (pa.is_file() and pb.is_file()):
            identical[name] = False
            out.add(name, SIMULATION, f"only in the {'CPU' if pa.is_file() else 'GPU'} run")
            continue
        identical[name] = pa.read_bytes() == pb.read_bytes()
        if identical[name]:
            continue
        before = len(out.items)
        if name.startswith("gt_exact_"):
            compare_exact(pa, pb, name, out)
        elif name.startswith("gt_rectified_"):
            compare_gt(pa, pb, name, out)
        elif name.startswith("events_"):
            compare_events(pa, pb, name, out)
        elif name == "tracks.npz":
            compare_tracks(pa, pb, out)
        elif name == "dense.npz":
            compare_dense(pa, pb, out)
        else:  # calibration.yaml, info.yaml: from the rig and the spec
            out.add(name, SIMULATION, "differs: written from the simulated rig and the spec, it must match")
        if len(out.items) == before:
            out.add(name, SIMULATION, "the bytes differ but the values read back are equal (formatting?)")
    return identical, out


def video_folder(out: Path) -> Path:
    return out / "test" / "case_1" / "1"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolutions", nargs="+", default=["640x512", "1280x1024"])
    ap.add_argument("--frames", type=int, default=20, help="frames per video after the first (default 20)")
    ap.add_argument("--preset", default="default", help="preset or mix (mixed: its first case's preset)")
    ap.add_argument("--truth-resolution", default="640x512",
                    help="the extra video with --tracks and dense maps (default 640x512; 'none' to skip)")
    ap.add_argument("--keypoints", type=int, default=2)
    ap.add_argument("--tracks", type=int, default=256, help="point tracks of the truth video (default 256)")
    ap.add_argument("--no-dense", action="store_true", help="no dense maps in the truth video")
    ap.add_argument("--compare-variant", default=GPU,
                    help=f"the variant compared with {CPU} (default {GPU}; {CPU}: a self-check, no GPU needed)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=240, help="seconds per video before giving up on it")
    ap.add_argument("--budget", type=float, default=540,
                    help="seconds for the whole check (default 540): a video that would start later is skipped")
    ap.add_argument("--out", type=Path, help="keep the videos here (default: a temporary folder, removed)")
    for hidden in ("--_probe", "--_variant", "--_resolution", "--_out"):
        ap.add_argument(hidden, help=argparse.SUPPRESS)
    ap.add_argument("--_tracks", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--_dense", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._probe:
        print(json.dumps(probe_cuda(args._probe)))
        return 0
    if args._variant:
        print(json.dumps(render_child(args)))
        return 0

    t_start = time.perf_counter()
    other = args.compare_variant
    cpu_model = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                      if line.startswith("model name")), platform.processor())
    import synthsurg

    print(f"machine: {os.cpu_count()} cores ({cpu_model}), load average {os.getloadavg()[0]:.1f}; python "
          f"{platform.python_version()}; synthsurg from {Path(synthsurg.__file__).parent}", flush=True)
    gpu_ok = True
    if other != CPU:
        probe, tail = run_child(["--_probe", other], 180)
        if probe is None or not probe["ok"]:
            libs = ", ".join(f"{k} {v}" for k, v in (probe or {}).get("libs", {}).items())
            why = (probe or {}).get("error") or tail
            print(f"no CUDA: GPU part skipped ({other}: {why}; {libs or 'libraries not probed'}; device: "
                  f"{(probe or {}).get('device', '?')})", flush=True)
            if probe and "not loadable" in probe["libs"].get("libnvoptix.so.1", "") and \
                    "found" == probe["libs"].get("libcuda.so.1"):
                print("  libcuda loads but libnvoptix (OptiX, part of the NVIDIA driver) does not: in a container, "
                      "NVIDIA_DRIVER_CAPABILITIES must include graphics (e.g. compute,utility,graphics)")
            gpu_ok = False
        else:
            libs = ", ".join(f"{k} {v}" for k, v in probe["libs"].items())
            print(f"{other}: works; device {probe.get('device')}; {libs}", flush=True)
    roles = [("cpu", CPU)] + ([("other", other)] if gpu_ok else [])  # "other" may be llvm_ad_rgb too (self-check)

    root = Path(args.out or tempfile.mkdtemp(prefix="synthsurg-gpu-check-")).resolve()
    root.mkdir(parents=True, exist_ok=True)
    runs = [(res, 0, False) for res in args.resolutions]
    if args.truth_resolution.lower() != "none":  # after the first resolution: the comparison matters more
        runs.insert(1, (args.truth_resolution, args.tracks, not args.no_dense))
    results: dict = {}
    for res, tracks, dense in runs:
        for role, v in roles:
            key = (res, tracks, dense, role)
            out = root / f"{res}-{'truth' if tracks or dense else 'speed'}-{role}-{v}"
            if out.exists():
                shutil.rmtree(out)
            flags = ["--_variant", v, "--_resolution", res, "--_out", str(out), "--_tracks", str(tracks),
                     "--preset", args.preset, "--frames", str(args.frames), "--seed", str(args.seed),
                     "--keypoints", str(args.keypoints)] + (["--_dense"] if dense else [])
            left = args.budget - (time.perf_counter() - t_start)
            r, tail = run_child(flags, min(args.timeout, left))
            if r is None and tail.startswith("timed out") and left < args.timeout:
                tail = f"skipped: --budget spent ({tail})"
            results[key] = (r, out, tail)
            extra = f", {tracks} tracks{', dense maps' if dense else ''}" if tracks or dense else ""
            if r is None:
                print(f"{res} {v}{extra}: {'' if tail.startswith('skipped') else 'FAILED '}({tail})", flush=True)
            else:
                print(f"{res} {r['preset']} {v}{extra}: {r['pipeline_fps']:6.2f} stereo frames/s (pipeline, after the "
                      f"first frame), render_frame alone {r['render_fps']:6.2f}; first frame's render "
                      f"{r['first_frame_render_s']:.2f} s, scene build {r['scene_s']:.2f} s, whole video "
                      f"{r['wall_s']:.1f} s ({r['frames']} frames"
                      f"{', ' + str(r['attempts']) + ' draws' if r['attempts'] > 1 else ''}), "
                      f"peak RSS {r['peak_rss_mb']:.0f} MB", flush=True)

    print(f"\nfrom the same run on this machine ({other if gpu_ok else 'GPU skipped'} vs {CPU}):")
    for res, tracks, dense in runs:
        if tracks or dense:
            continue
        c, g = results[(res, 0, False, "cpu")][0], results.get((res, 0, False, "other"), (None,))[0]
        if c and g:
            print(f"  {res}: pipeline {c['pipeline_fps']:.2f} -> {g['pipeline_fps']:.2f} stereo frames/s "
                  f"({g['pipeline_fps'] / c['pipeline_fps']:.1f}x), render_frame {c['render_fps']:.2f} -> "
                  f"{g['render_fps']:.2f} ({g['render_fps'] / c['render_fps']:.1f}x)")
        elif c:
            print(f"  {res}: CPU {c['pipeline_fps']:.2f} stereo frames/s (pipeline), {c['render_fps']:.2f} "
                  "render_frame")

    worst = compared = skipped_pairs = 0
    if gpu_ok:
        print(f"\nground truth: {other} against {CPU}, file by file")
        for res, tracks, dense in runs:
            c, ca, c_tail = results[(res, tracks, dense, "cpu")]
            g, ga, g_tail = results[(res, tracks, dense, "other")]
            label = f"{res}{' (tracks, dense)' if tracks or dense else ''}"
            if c is None or g is None:
                skipped = all(r is not None or t.startswith("skipped") for r, t in ((c, c_tail), (g, g_tail)))
                print(f"  {label}: not compared ({'skipped: --budget spent' if skipped else 'a run failed'})")
                worst = worst if skipped else max(worst, EXIT_SIMULATION)
                skipped_pairs += skipped
                continue
            compared += 1
            identical, findings = compare_folders(video_folder(ca), video_folder(ga))
            same = [n for n, ok in identical.items() if ok]
            print(f"  {label}: {len(same)} of {len(identical)} files byte-identical"
                  + (f"; differ: {', '.join(n for n, ok in identical.items() if not ok)}" if len(same) < len(identical)
                     else f" ({', '.join(same)})"))
            for file, kind, text in findings.items:
                print(f"    {file} [{kind}]: {text}")
            if SIMULATION in findings.kinds():
                worst = max(worst, EXIT_SIMULATION)
            elif findings.items and worst != EXIT_SIMULATION:
                worst = EXIT_RAY_CAST
            px = compare_video(video_folder(ca) / "video.mp4", video_folder(ga) / "video.mp4")
            print(f"    video.mp4 pixels (decoded, {px['frames'][0]} vs {px['frames'][1]} frames): mean |diff| "
                  f"{px['mean_abs']:.3f} levels, {px['equal_pct']:.2f}% equal, max {px['max']}")
    print(f"\n{time.perf_counter() - t_start:.0f} s in all; load average {os.getloadavg()[0]:.1f}")
    if args.out is None:
        shutil.rmtree(root, ignore_errors=True)
    if not gpu_ok:
        failed = [k[0] for k, (r, _, tail) in results.items() if r is None and not tail.startswith("skipped")]
        if failed:
            print(f"no CUDA: GPU part skipped; and the CPU part failed at {', '.join(failed)} (exit 1)")
            return EXIT_SIMULATION
        print("no CUDA: GPU part skipped; CPU part done (exit 3)")
        return EXIT_NO_CUDA
    summary = {0: "every GT file matches byte for byte", EXIT_SIMULATION: "a difference in what the float64 "
               "simulation gives (or a run failed): a bug to look at", EXIT_RAY_CAST: "differences only in ray-cast "
               "results (see above)"}[worst]
    if not compared:
        print("nothing was compared (exit 1)")
        return EXIT_SIMULATION
    more = f"; {skipped_pairs} of {compared + skipped_pairs} comparisons skipped (--budget)" if skipped_pairs else ""
    print(f"{summary}{more} (exit {worst})")
    return worst


if __name__ == "__main__":
    sys.exit(main())
