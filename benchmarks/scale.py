"""Executors side by side, in one run, on the same videos: videos/min and frames/s of the local executor,
of Ray with one worker of all cores, and of Ray with one worker per core; each worker process's peak RSS;
where the time of a video goes; and what Ray adds per video against a 200-frame video.

    python benchmarks/scale.py [--n 8] [--frames 25] [--preset mixed] [--spp N] [--max-calls 8] [--out DIR]

Each configuration renders the same n videos (same seed) into its own folder; Ray runs on one embedded
instance of all this machine's cores, started once (its start-up time is reported, not counted). The local
runs are `python -m synthsurg generate` in a child process of this script (the same code path as generate.py).
The 200-frame video time is extrapolated from the local run's per-frame rate and per-video fixed cost.

Where time goes, per video (mean seconds and % of the video's time), measured by wrapping the pipeline's own
functions in the process that renders (this script's child for local, each Ray worker for Ray); no timer is in
the production code. Each function's time is its own (exclusive of the timed functions it calls):
  sched      Ray: the task's start in its worker minus its submission, or minus the moment a worker was last
             freed if that is later (queueing behind other videos is not counted); includes starting a fresh
             worker process when the last one was recycled
  setup      Ray: the task's thread limits and, in a fresh worker, importing Mitsuba/drjit (_limit_threads), and
             the rest of render_task around render_video
  scene      build_world + MitsubaRenderer.__init__ (the scene load)
  simulate   World.state (the frame's deformation, tools, camera, blood; sub-frames for motion blur too)
  update     MitsubaRenderer.update (vertex buffers and transforms into Mitsuba, its BVH rebuild)
  render     render_frame (both views, sub-frames where motion blurs); `f0` is its first frame alone
             (kernel compilation, or loading them from drjit's cache, in a fresh process)
  truth      VideoTruth.label (keypoint labels, their ray casts, point tracks) + truth.dense.cast (--dense)
  kp+files   pick_points, track_points_for, VideoTruth.finish, write_truth (keypoint draw, truth files)
  enc wait   what the main thread waits for the encoder thread: VideoSink.put (queue full) and its close
             (the last frames, x264's flush)
  other      the rest of render_video (rectification, dense maps, the folder's rename, ...)
  return     Ray: the task's end in its worker to the driver having its result
and, on the encoder thread, overlapping the above (not in the sum): the endoscope's image formation
(Endoscope.__call__) and x264 (StereoVideoWriter.write, and its close on the main thread).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("scene", "simulate", "update", "render", "truth", "kp+files", "enc wait")  # of render_video, main thread
RAY_PHASES = ("sched", "setup")  # before render_video (Ray only); "return" after it
ENCODER = ("formation", "x264")  # on the encoder thread


# --- timers around the pipeline's functions, in the process that renders ---
def install_timers() -> dict:
    """Wrap the pipeline's functions (module and class attributes) with timers, once per process. Returns the
    store: "phases" accumulates the current video's seconds per key, "videos" one record per rendered video.
    Times are exclusive: a timed function called inside another (World.state inside render_frame for motion
    blur, MitsubaRenderer.update inside track_points_for) counts in its own key only."""
    import threading
    from collections import defaultdict

    from synthsurg import stages
    from synthsurg.executors import VideoTask, ray_executor
    from synthsurg.format.video import StereoVideoWriter
    from synthsurg.render.optics import Endoscope
    from synthsurg.render.renderer import MitsubaRenderer
    from synthsurg.truth import dense
    from synthsurg.truth.video_truth import VideoTruth
    from synthsurg.world.timeline import World
    from synthsurg.writers import VideoSink

    store = getattr(VideoTask.render, "_timer_store", None)
    if store is not None:  # installed already in this process
        return store
    store = {"phases": defaultdict(float), "videos": [], "setup": 0.0}
    local = threading.local()  # per thread: the seconds of timed calls nested in the running one

    def wrap(owner, name, key):
        f = getattr(owner, name)

        def timed(*a, **kw):
            stack = local.__dict__.setdefault("stack", [])
            stack.append(0.0)
            t = time.perf_counter()
            try:
                return f(*a, **kw)
            finally:
                dt = time.perf_counter() - t
                own = dt - stack.pop()
                if stack:
                    stack[-1] += dt
                store["phases"][key] += own
                if name == "render_frame" and a[2] == 0:
                    store["phases"]["f0"] += own

        timed._timer_store = store
        setattr(owner, name, timed)

    for owner, name, key in ((stages, "build_world", "scene"), (MitsubaRenderer, "__init__", "scene"),
                             (World, "state", "simulate"), (MitsubaRenderer, "update", "update"),
                             (stages, "render_frame", "render"),
                             (VideoTruth, "label", "truth"), (dense, "cast", "truth"),
                             (stages, "pick_points", "kp+files"), (stages, "track_points_for", "kp+files"),
                             (VideoTruth, "finish", "kp+files"), (stages, "write_truth", "kp+files"),
                             (VideoSink, "put", "enc wait"), (VideoSink, "__exit__", "enc wait"),
                             (Endoscope, "__call__", "formation"), (StereoVideoWriter, "write", "x264"),
                             (StereoVideoWriter, "close", "x264")):
        wrap(owner, name, key)

    limit = ray_executor._limit_threads

    def timed_limit(*a, **kw):
        t = time.perf_counter()
        try:
            return limit(*a, **kw)
        finally:
            store["setup"] += time.perf_counter() - t

    ray_executor._limit_threads = timed_limit
    render = VideoTask.render

    def timed_render(self, on_frames=lambda n: None):
        store["phases"] = defaultdict(float)
        start, t = time.time(), time.perf_counter()
        render(self, on_frames)
        store["videos"].append({"label": self.label, "preset": self.spec.name, "frames": self.n_frames,
                                "start": start, "total": time.perf_counter() - t, "phases": dict(store["phases"])})

    timed_render._timer_store = store
    VideoTask.render = timed_render
    return store


def timed_render_task(task, threads: int) -> dict:
    """Runs in a Ray worker (pickled by value from this script): the executor's render_task, timed; its result
    plus "timing" (this video's record, the task's start and end, the setup seconds)."""
    import time as _time

    import synthsurg
    from synthsurg.executors import ray_executor

    start = _time.time()
    store = install_timers()
    store["setup"] = 0.0
    original = ray_executor.render_task  # a worker imports the module afresh: the executor's own function
    assert original is not timed_render_task
    n = len(store["videos"])
    result = original(task, threads)
    video = store["videos"][-1] if len(store["videos"]) > n else None
    return result | {"timing": {"video": video, "start": start, "end": _time.time(), "setup": store["setup"]},
                     "synthsurg": synthsurg.__file__}


def local_child(json_path: str, generate_args: list[str]) -> None:
    """Runs as this script's child: `python -m synthsurg generate ARGS` with the timers; the records as JSON."""
    store = install_timers()
    from synthsurg.cli import main

    rc = main(["generate", *generate_args])
    import synthsurg

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    Path(json_path).write_text(json.dumps({"videos": store["videos"], "pid": os.getpid(), "peak_rss_bytes": peak,
                                           "synthsurg": synthsurg.__file__}))
    sys.exit(rc)


def cli_args(args, out: Path, n: int, frames: int) -> list[str]:
    a = ["--out", str(out), "--n", str(n), "--frames", str(frames), "--preset", args.preset, "--seed", str(args.seed),
         "--variant", args.variant, "--quiet"]
    return a + (["--spp", str(args.spp)] if args.spp else [])


def run_local(args, out: Path, n: int, frames: int) -> tuple[float, int, list[dict]]:
    """Seconds, peak RSS (bytes) and per-video timings of `python -m synthsurg generate` in a child process."""
    record = out.with_name(out.name + ".timings.json")
    t = time.perf_counter()
    subprocess.run([sys.executable, __file__, "--_local-child", str(record), "--", *cli_args(args, out, n, frames)],
                   check=True, stdout=subprocess.DEVNULL)
    seconds = time.perf_counter() - t
    child = json.loads(record.read_text())
    videos = [v | {"sched": 0.0, "setup": 0.0, "return": 0.0, "synthsurg": child["synthsurg"]} for v in child["videos"]]
    return seconds, child["peak_rss_bytes"], videos


def run_ray(args, out: Path, cpus: int, max_calls: int):
    from synthsurg.executors import ray_executor
    from synthsurg.pipeline import generate, plan_from_args

    class TimedRayExecutor(ray_executor.RayExecutor):
        """Notes when the tasks are submitted and when the driver gets each result."""

        def run(self, tasks, progress):
            self.submitted, self.received = time.time(), {}
            finished = progress.finished

            def noted(task, frames=0):
                self.received[task.label] = time.time()
                finished(task, frames)

            progress.finished = noted
            super().run(tasks, progress)

    ns = argparse.Namespace(preset=args.preset, frames=args.frames, fps=None, spp=args.spp, resolution=None, set=[])
    executor = TimedRayExecutor(cpus_per_video=cpus, max_calls=max_calls)
    saved = ray_executor.render_task
    ray_executor.render_task = timed_render_task  # RayExecutor.run makes its remote function from this name
    try:
        t = time.perf_counter()
        generate(plan_from_args(ns), out, args.n, args.seed, variant=args.variant, progress=False, executor=executor)
        seconds = time.perf_counter() - t
    finally:
        ray_executor.render_task = saved
    return seconds, executor.results, ray_videos(executor)


def check_imports(timings: list[tuple[str, list[dict]]]) -> None:
    """Warn when a rendering process imported another synthsurg than this script (a stale install)."""
    import synthsurg

    seen = {v["synthsurg"] for _, videos in timings for v in videos}
    if seen != {synthsurg.__file__}:
        print(f"WARNING: not every process imported this synthsurg ({synthsurg.__file__}): {sorted(seen)}")


def ray_videos(executor) -> list[dict]:
    """Per rendered video: its record from the worker, with sched, setup and return (see the docstring)."""
    timed = sorted((r for r in executor.results if r["timing"]["video"]), key=lambda r: r["timing"]["start"])
    ends = sorted(r["timing"]["end"] for r in executor.results)
    out = []
    for r in timed:
        t = r["timing"]
        freed = max([e for e in ends if e <= t["start"]], default=executor.submitted)
        video = t["video"]
        out.append(video | {"sched": t["start"] - max(executor.submitted, freed), "setup": t["setup"],
                            "synthsurg": r["synthsurg"],
                            "wrapper": (t["end"] - t["start"]) - t["setup"] - video["total"],
                            "return": executor.received[r["label"]] - t["end"], "pid": r["pid"]})
    return out


def video_seconds(v: dict) -> float:
    """A video's time as its executor spends it: scheduling, setup, render_video, return."""
    return v["sched"] + v["setup"] + v.get("wrapper", 0.0) + v["total"] + v["return"]


def phase_table(rows: list[tuple[str, list[dict]]]) -> None:
    cols = (*RAY_PHASES, *PHASES, "other", "return")
    print("\nwhere time goes, mean per video: seconds (% of the video's time); render's f0 is its first frame; "
          "encoder thread alongside (overlaps, not in the sum)")
    print(f"{'configuration':<34} {'n':>2} " + " ".join(f"{c:>12}" for c in cols) + f" {'f0':>6} {'total s':>8}  "
          + " ".join(f"{c:>12}" for c in ENCODER))
    for label, videos in rows:
        if not videos:
            continue
        total = sum(video_seconds(v) for v in videos) / len(videos)

        def mean(f) -> float:
            return sum(f(v) for v in videos) / len(videos)

        values = {c: mean(lambda v, c=c: v[c]) for c in ("sched", "return")}
        values["setup"] = mean(lambda v: v["setup"] + v.get("wrapper", 0.0))  # with the rest of render_task
        values |= {c: mean(lambda v, c=c: v["phases"].get(c, 0.0)) for c in (*PHASES, *ENCODER, "f0")}
        values["other"] = mean(lambda v: v["total"] - sum(v["phases"].get(c, 0.0) for c in PHASES))
        cell = lambda c: f"{values[c]:6.2f} ({100 * values[c] / total:2.0f}%)"  # noqa: E731
        print(f"{label:<34} {len(videos):>2} " + " ".join(f"{cell(c):>12}" for c in cols)
              + f" {values['f0']:6.2f} {total:8.2f}  " + " ".join(f"{cell(c):>12}" for c in ENCODER))


def round_trip_s(ray, repeats: int = 20) -> float:
    """Seconds of a no-op task's round trip on a warm worker: what Ray's scheduling adds to each video."""
    noop = ray.remote(num_cpus=1)(lambda: None)
    ray.get(noop.remote())
    t = time.perf_counter()
    for _ in range(repeats):
        ray.get(noop.remote())
    return (time.perf_counter() - t) / repeats


def main() -> None:
    if sys.argv[1:2] == ["--_local-child"]:
        local_child(sys.argv[2], sys.argv[4:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=8, help="videos per configuration (default 8)")
    ap.add_argument("--frames", type=int, default=25, help="frames per video (default 25)")
    ap.add_argument("--preset", default="mixed")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--max-calls", type=int, default=8)
    ap.add_argument("--out", type=Path, help="keep the datasets here (default: a temporary folder)")
    args = ap.parse_args()

    import ray

    cores = os.cpu_count() or 1
    root = Path(args.out or tempfile.mkdtemp(prefix="synthsurg-scale-")).resolve()
    if root.exists() and args.out is None:
        shutil.rmtree(root)
    root.mkdir(parents=True, exist_ok=True)
    rows = []
    timings = []
    print(f"{args.n} videos of {args.frames} frames, preset {args.preset}, {cores} cores, seed {args.seed}; load "
          f"average {os.getloadavg()[0]:.1f} (other work on these cores slows every row alike)", flush=True)

    # a per-video fixed cost and a per-frame cost, from two local runs of one video (for the 200-frame estimate)
    short, _, _ = run_local(args, root / "one-short", 1, 2)
    one, _, _ = run_local(args, root / "one", 1, args.frames)
    per_frame = (one - short) / (args.frames - 2)
    fixed = one - per_frame * args.frames

    seconds, rss, videos = run_local(args, root / "local", args.n, args.frames)
    label = "local (this process, drjit threads: all cores)"
    rows.append((label, seconds, {"local": rss}))
    timings.append(("local", videos))

    t = time.perf_counter()
    ray.init(address="local", num_cpus=cores, include_dashboard=False, log_to_driver=False, logging_level="ERROR",
             object_store_memory=256 << 20)
    ray_start = time.perf_counter() - t
    try:
        k = args.max_calls
        for label, cpus, max_calls in ((f"ray 1 worker x {cores} cores, --max-calls {k}", cores, k),
                                       (f"ray {cores} workers x 1 core, --max-calls {k}", 1, k),
                                       (f"ray {cores} workers x 1 core, --max-calls 1", 1, 1)):
            seconds, results, videos = run_ray(args, root / f"ray-{cpus}-{max_calls}", cpus, max_calls)
            peaks: dict = {}
            for r in results:
                peaks[r["pid"]] = max(peaks.get(r["pid"], 0), r["peak_rss_bytes"])
            rows.append((label, seconds, peaks))
            timings.append((label.removeprefix("ray ").replace("--max-calls", "calls").replace("worker", "wkr"),
                            videos))
        round_trip = round_trip_s(ray)
    finally:
        ray.shutdown()

    frames = args.n * args.frames
    print(f"\n{'configuration':<48} {'s':>7} {'videos/min':>11} {'frames/s':>9}  peak RSS per worker (MB)")
    for label, seconds, peaks in rows:
        rss = ", ".join(f"{v / 2**20:.0f}" for v in peaks.values())
        print(f"{label:<48} {seconds:7.1f} {args.n / seconds * 60:11.2f} {frames / seconds:9.2f}  {rss}")
    check_imports(timings)
    phase_table([("ray " + label if i else label, v) for i, (label, v) in enumerate(timings)])

    video_200 = fixed + 200 * per_frame
    # a fresh worker per video (--max-calls 1) against one per K videos, cores workers side by side
    per_worker = -(-args.n // cores)  # videos each worker renders
    extra_starts = per_worker - -(-per_worker // max(args.max_calls, 1))
    fresh = max(0.0, rows[3][1] - rows[2][1]) / max(extra_starts, 1)
    per_video = round_trip + fresh / max(args.max_calls, 1)
    print(f"\nembedded Ray start-up {ray_start:.1f} s (once per run, not counted above)")
    print(f"Ray per video: task round trip {round_trip * 1e3:.1f} ms; a fresh worker process (start, imports, "
          f"kernels) {fresh:.2f} s, once per --max-calls videos")
    print(f"a 200-frame video here (local, estimated: {fixed:.1f} s fixed + {per_frame:.3f} s/frame): {video_200:.1f} s; "
          f"Ray adds {per_video:.2f} s per video with --max-calls {args.max_calls} = "
          f"{100 * per_video / video_200:.1f}%, {round_trip + fresh:.2f} s = "
          f"{100 * (round_trip + fresh) / video_200:.1f}% with --max-calls 1")
    # measured per video in the 1-worker run: what Ray adds outside render_video, and the same videos against local
    local_videos, one_worker = timings[0][1], timings[1][1]
    outside = [v["sched"] + v["setup"] + v["wrapper"] + v["return"] for v in one_worker]
    by_label = {v["label"]: v for v in local_videos}
    pairs = [video_seconds(v) - video_seconds(by_label[v["label"]]) for v in one_worker if v["label"] in by_label]
    mean_outside = sum(outside) / len(outside)
    print(f"measured in the run of {rows[1][0]}: Ray's own time per video (sched + setup + return, mean over "
          f"{len(outside)}; max {max(outside):.2f} s) {mean_outside:.2f} s = {100 * mean_outside / video_200:.1f}% of "
          f"the 200-frame video (target < 5%: {'met' if mean_outside < 0.05 * video_200 else 'NOT met'})")
    if pairs:
        mean_pair = sum(pairs) / len(pairs)
        print(f"the same {len(pairs)} videos, Ray's time minus local's (everything, incl. a fresh worker's imports, "
              f"scene load and kernels; noisy on shared cores): mean {mean_pair:+.2f} s = "
              f"{100 * mean_pair / video_200:+.1f}% of the 200-frame video (range {min(pairs):+.2f} to "
              f"{max(pairs):+.2f} s)")
    print(f"load average at the end {os.getloadavg()[0]:.1f} ({cores} cores; other work on them slows every row)")
    print(json.dumps({"rows": [(label, s, {str(k): v for k, v in p.items()}) for label, s, p in rows],
                      "ray_start_s": ray_start, "round_trip_s": round_trip, "fresh_worker_s": fresh,
                      "video_200_s": video_200, "timings": timings}))
    if args.out is None:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
