"""Where the main job's time goes: per preset, the time of each stage of rendering a few short videos, in ms
a frame and as a share of the wall time, and the per-video set-up in seconds.

    python benchmarks/stage_times.py [--presets mixed] [--videos 2] [--frames 30] [--seed 0] [--tracks 0]
        [--resolution WxH] [--spp N]

The last line per preset is the floor that no change outside Mitsuba moves at the same image: the render
kernel's execution and the acceleration structure's rebuild.

Each preset of the mix (scaled down as the mix scales it) renders --videos videos one after another in this
process, as the local executor does. Stages (exclusive times: a stage's time leaves out the stages timed
inside it):
  world build      spec -> world: meshes, textures, charts, the timeline (build_world)
  scene set-up     the Mitsuba scene: materials and bitmaps, the meshes' upload (MitsubaRenderer())
  upload           per frame: the moved shapes' positions and their normals' kernels (update, less the rebuild)
  accel rebuild    Mitsuba's update of the scene: every moved mesh, then the whole acceleration structure
                   (SceneParameters.update + sync)
  render kernel    the render kernels' execution (drjit's kernel history)
  render tracing   the rest of the frames' render calls: Mitsuba tracing the integrator, the tone curve, the copy
  kernel compile   drjit's code generation (at every launch) and LLVM compiles (of a kernel in no cache),
                   wherever they happen
  truth rays       ray casts for keypoints, tracks and dense maps (surface_hits)
  writers          the truth files (write_truth) and, on the encoder's own thread, image formation + x264
                   (that thread overlaps the render: its time is not part of the wall time's split)
  other            the rest of the wall time: simulation, labels, keypoint choice
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

STAGES = ("world build", "scene set-up", "upload", "accel rebuild", "render kernel", "render tracing", "kernel compile",
          "truth rays", "writers", "other")
RENDER = "render tracing"  # render_frame's stage; its kernels' execution is counted as "render kernel"
ENCODER = "encode (own thread)"


class Timers:
    """Exclusive wall time per stage on the main thread, the encoder thread's time apart, drjit's compile
    time taken out of whatever stage compiled, and the render calls' kernel execution out of theirs."""

    def __init__(self, dr):
        self.dr = dr
        self.totals: dict[str, float] = defaultdict(float)
        self._stack: list[list] = []  # [stage, seconds spent in stages timed inside it]
        self._main = threading.get_ident()

    def _history(self) -> float:
        """Seconds of compiles since the last call; the kernels' execution is the render kernel's when they ran
        in a render call (the stage on top), and is left in that stage's time otherwise."""
        history = self.dr.kernel_history()
        if self._stack and self._stack[-1][0] == RENDER:
            executed = sum(k.get("execution_time", 0.0) for k in history) / 1e3
            self.totals["render kernel"] += executed
            self._stack[-1][1] += executed  # taken out of the render call's own time, as a stage inside it
        return sum(k.get("codegen_time", 0.0) + k.get("backend_time", 0.0) for k in history) / 1e3

    def wrap(self, owner, name: str, stage: str, sync: bool = False) -> None:
        real = getattr(owner, name)
        timers = self

        def timed(*a, **k):
            if threading.get_ident() != timers._main:
                t0 = time.perf_counter()
                try:
                    return real(*a, **k)
                finally:
                    timers.totals[ENCODER] += time.perf_counter() - t0
            timers.totals["kernel compile"] += timers._history()  # what ran before belongs to the outer stage
            timers._stack.append([stage, 0.0])
            t0 = time.perf_counter()
            try:
                out = real(*a, **k)
                if sync:
                    timers.dr.sync_thread()
                return out
            finally:
                elapsed = time.perf_counter() - t0
                compiled = timers._history()
                _, inner = timers._stack.pop()
                timers.totals["kernel compile"] += compiled
                timers.totals[stage] += elapsed - inner - compiled
                if timers._stack:
                    timers._stack[-1][1] += elapsed

        setattr(owner, name, timed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", default="mixed", help="a mix preset (each of its presets) or one preset")
    ap.add_argument("--videos", type=int, default=2)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tracks", type=int, default=0)
    ap.add_argument("--resolution", help="WxH instead of the mix's sizes")
    ap.add_argument("--spp", type=int, help="samples per pixel instead of the presets'")
    args = ap.parse_args()

    from synthsurg.render.mitsuba_env import import_mitsuba

    import_mitsuba("llvm_ad_rgb")
    import drjit as dr

    from synthsurg import stages, writers
    from synthsurg.format import video
    from synthsurg.pipeline import generate
    from synthsurg.render import optics, renderer
    from synthsurg.spec import load_plan
    from mitsuba.python.util import SceneParameters

    overrides = {"video.n_frames": args.frames}
    if args.resolution:
        w, h = (int(x) for x in args.resolution.split("x"))
        overrides.update({"video.width_px": w, "video.height_px": h})
    if args.spp:
        overrides["video.spp"] = args.spp
    plan = load_plan(args.presets, overrides)
    # the process's imports and first uses (once per process, not per video) kept out of the first preset's row:
    # one world and scene of it made before the timers are in place
    stages._scene(plan.choices[0], args.seed, 10_000, plan.choices[0].video.spp, "llvm_ad_rgb")
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    timers = Timers(dr)
    R = renderer.MitsubaRenderer
    timers.wrap(stages, "build_world", "world build")
    timers.wrap(R, "__init__", "scene set-up")
    timers.wrap(R, "update", "upload", sync=True)
    timers.wrap(SceneParameters, "update", "accel rebuild", sync=True)
    timers.wrap(stages, "render_frame", RENDER)
    timers.wrap(R, "surface_hits", "truth rays")
    timers.wrap(stages, "write_truth", "writers")
    timers.wrap(optics.Endoscope, "__call__", ENCODER)
    timers.wrap(video.StereoVideoWriter, "write", ENCODER)
    assert writers  # the sinks use format.video's writer, wrapped above
    rows = {}  # preset -> (wall s, stage totals s, floor s)
    frames = args.videos * args.frames
    for spec in plan.choices:
        timers.totals.clear()
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            generate(spec, Path(tmp) / "ds", n=args.videos, seed=args.seed, per_case=args.videos,
                     variant="llvm_ad_rgb", progress=False, n_tracks=args.tracks)
            wall = time.perf_counter() - t0
        t = dict(timers.totals)
        t["other"] = wall - sum(t.get(s, 0.0) for s in STAGES if s != "other")
        floor = t.get("render kernel", 0.0) + t.get("accel rebuild", 0.0)
        rows[spec.name] = (wall, t, floor)
        setup_s = (t.get("world build", 0.0) + t.get("scene set-up", 0.0)) / args.videos
        print(f"{spec.name} ({spec.video.width_px}x{spec.video.height_px}, {spec.video.spp} spp): {wall:.1f} s for "
              f"{args.videos} x {args.frames} frames; set-up {setup_s:.2f} s a video "
              f"({100 * setup_s * args.videos / wall:.0f} %)", flush=True)
        for s in (*STAGES, ENCODER):
            print(f"  {s:20s} {1e3 * t.get(s, 0.0) / frames:8.1f} ms/frame  {100 * t.get(s, 0.0) / wall:5.1f} %")
        print(f"  floor: render kernel + accel rebuild {1e3 * floor / frames:.1f} ms/frame, {100 * floor / wall:.0f} % "
              "of the wall time")
    names = list(rows)
    setup_all = sum(rows[n][1].get("world build", 0.0) + rows[n][1].get("scene set-up", 0.0) for n in names)
    wall_all = sum(rows[n][0] for n in names)
    print(f"\nall presets, {args.videos} videos each: set-up {setup_all / (len(names) * args.videos):.2f} s a video, "
          f"{100 * setup_all / wall_all:.0f} % of the wall time")
    print(f"\nms per frame ({args.videos} videos x {args.frames} frames per preset, the presets one after another in "
          "one process)")
    print(f"{'stage':20s}" + "".join(f"{n[:18]:>19s}" for n in names))
    for s in (*STAGES, ENCODER):
        print(f"{s:20s}" + "".join(f"{1e3 * rows[n][1].get(s, 0.0) / frames:19.1f}" for n in names))
    print(f"{'wall':20s}" + "".join(f"{1e3 * rows[n][0] / frames:19.1f}" for n in names))
    print(f"{'floor':20s}" + "".join(f"{1e3 * rows[n][2] / frames:19.1f}" for n in names))

if __name__ == "__main__":
    main()
