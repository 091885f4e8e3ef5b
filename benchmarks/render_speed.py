"""Generator throughput and overhead: stereo frames per second of the whole pipeline, and its time
over the pure Mitsuba time (params.update, which rebuilds the BVH, plus the frame's render call)
of the same frames, measured in the same run.

    python benchmarks/render_speed.py [--preset default] [--frames 40] [--resolutions 640x512 1280x1024]

Target: overhead ratio <= 1.25.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from synthsurg.outputs import VideoOutputs
from synthsurg.spec import load_preset
from synthsurg.stages import render_video


def pure_mitsuba_s(spec, seed: int, variant: str) -> float:
    from synthsurg.render.renderer import MitsubaRenderer
    from synthsurg.world.rig import ideal_view
    from synthsurg.world.timeline import build_world

    world = build_world(spec, seed, 0)
    rig = world.rig
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in
                  ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))
    renderer = MitsubaRenderer(world, views, spec.video.spp, variant)
    states = [world.state(f) for f in range(spec.video.n_frames)]
    renderer.update(states[0])
    renderer.render(0)  # compile the kernels outside the timing, as the pipeline's first frame does
    t0 = time.perf_counter()
    for f, s in enumerate(states):
        renderer.update(s)
        renderer.render(f)
    return time.perf_counter() - t0


def pipeline_s(spec, seed: int, variant: str) -> float:
    """Whole pipeline, first frame (kernel compilation, scene build) excluded like above."""
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        render_video(spec, seed, 0, Path(tmp) / "1", "case_1_1", VideoOutputs(variant=variant),
                     on_frames=lambda n: times.append(time.perf_counter()))
    return times[-1] - times[0], len(times) - 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--resolutions", nargs="+", default=["640x512", "1280x1024"])
    ap.add_argument("--variant", default="auto")
    args = ap.parse_args()
    for res in args.resolutions:
        w, h = (int(x) for x in res.split("x"))
        spec = load_preset(args.preset, {"video.width_px": w, "video.height_px": h, "video.n_frames": args.frames + 1})
        whole, n = pipeline_s(spec, 0, args.variant)
        pure = pure_mitsuba_s(spec, 0, args.variant) * n / (args.frames + 1)
        print(f"{res} {spec.name} spp={spec.video.spp}: pipeline {n / whole:6.2f} stereo frames/s, "
              f"pure Mitsuba {n / pure:6.2f} frames/s, overhead ratio {whole / pure:.2f}")


if __name__ == "__main__":
    main()
