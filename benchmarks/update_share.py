"""Where a frame's Mitsuba time goes with the organs of each case preset, and without them, side by side:
MitsubaRenderer.update (the changed shapes' vertex uploads and the acceleration structure's rebuild) against
the two views' render, per frame, over the same frames of the same video; with organs also with every
tissue face built (`cull=False`), against the renderer's default of only the faces some view shows
(render.cull; its one pass over the video's frames is timed apart, `cull s`).

    python benchmarks/update_share.py [--frames 30] [--preset mixed] [--spp 2]

Target: with organs, update stays a minor share of the frame; a rigid scene (rigid-cadaver) uploads nothing
after its first frame.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from synthsurg.render.cull import faces_in_view
from synthsurg.render.renderer import MitsubaRenderer
from synthsurg.spec import OrgansSpec, load_plan
from synthsurg.world.rig import ideal_view
from synthsurg.world.timeline import build_world


def timed(spec, frames: int, seed: int, cull: bool = True) -> tuple[float, float, int, float]:
    """Mean update and render seconds per frame, the tissue's vertex count, and the cull's seconds."""
    world = build_world(spec, seed, 0)
    rig = world.rig
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in
                  ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))
    t0 = time.perf_counter()
    if cull:
        faces_in_view(world, views)
    culling = time.perf_counter() - t0
    renderer = MitsubaRenderer(world, views, spec.video.spp, "llvm_ad_rgb", cull=cull)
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
    return update / frames, render / frames, len(world.tissue.vertices_mm), culling


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--preset", default="mixed")
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"{'preset':20s} {'organs':>10s} {'vertices':>8s} {'update ms':>9s} {'render ms':>9s} {'update %':>8s} "
          f"{'cull s':>6s}  (video of {load_plan(args.preset).choices[0].video.n_frames} frames)")
    for spec in load_plan(args.preset).choices:
        spec = dataclasses.replace(spec, video=dataclasses.replace(spec.video, spp=args.spp))
        bare = dataclasses.replace(spec, organs=dataclasses.replace(OrgansSpec(), hue_deg=spec.organs.hue_deg,
                                                                    saturation=spec.organs.saturation,
                                                                    gloss=spec.organs.gloss))
        for label, s, cull in (("yes", spec, True), ("yes, whole", spec, False), ("no", bare, True)):
            u, r, n, c = timed(s, args.frames, args.seed, cull)
            print(f"{spec.name:20s} {label:>10s} {n:8d} {1e3 * u:9.1f} {1e3 * r:9.1f} {100 * u / (u + r):7.1f} % "
                  f"{c:6.2f}", flush=True)


if __name__ == "__main__":
    main()
