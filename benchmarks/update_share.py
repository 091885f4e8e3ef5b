"""Where a frame's Mitsuba time goes with the organs of each case preset, and without them, side by side:
MitsubaRenderer.update (the changed shapes' vertex uploads and the acceleration structure's rebuild) against
the two views' render, per frame, over the same frames of the same video.

    python benchmarks/update_share.py [--frames 30] [--preset mixed] [--spp 2]

Target: with organs, update stays a minor share of the frame (it was 24 % of a video's time with the bed
alone, benchmarks/scale.py, 2026-12-15); a rigid scene (rigid-cadaver) uploads nothing after its first frame.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from synthsurg.render.renderer import MitsubaRenderer
from synthsurg.spec import OrgansSpec, load_plan
from synthsurg.world.rig import ideal_view
from synthsurg.world.timeline import build_world


def timed(spec, frames: int, seed: int) -> tuple[float, float, int]:
    """Mean update and render seconds per frame, and the tissue's vertex count."""
    world = build_world(spec, seed, 0)
    rig = world.rig
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in
                  ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))
    renderer = MitsubaRenderer(world, views, spec.video.spp, "llvm_ad_rgb")
    states = [world.state(f) for f in range(frames + 1)]
    renderer.update(states[0])
    renderer.render(0)  # kernels compiled outside the timing
    update = render = 0.0
    for f, s in enumerate(states[1:], 1):
        t0 = time.perf_counter()
        renderer.update(s)
        t1 = time.perf_counter()
        renderer.render(f)
        update, render = update + t1 - t0, render + time.perf_counter() - t1
    return update / frames, render / frames, len(world.tissue.vertices_mm)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--preset", default="mixed")
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"{'preset':20s} {'organs':>6s} {'vertices':>8s} {'update ms':>9s} {'render ms':>9s} {'update %':>8s}")
    for spec in load_plan(args.preset).choices:
        spec = dataclasses.replace(spec, video=dataclasses.replace(spec.video, spp=args.spp))
        bare = dataclasses.replace(spec, organs=dataclasses.replace(OrgansSpec(), hue_deg=spec.organs.hue_deg,
                                                                    saturation=spec.organs.saturation,
                                                                    gloss=spec.organs.gloss))
        for label, s in (("yes", spec), ("no", bare)):
            u, r, n = timed(s, args.frames, args.seed)
            print(f"{spec.name:20s} {label:>6s} {n:8d} {1e3 * u:9.1f} {1e3 * r:9.1f} {100 * u / (u + r):7.1f} %",
                  flush=True)


if __name__ == "__main__":
    main()
