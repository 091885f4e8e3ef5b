"""The gauze swabs of a case preset's videos: how much of each swab's surface lies under the tissue (its edges
cut through an organ's shoulder), how much blood it soaks, and what its stain costs.

    python benchmarks/gauze.py [--preset nephrectomy-lowres] [--videos 8] [--seed 0]

Per swab pass, over 25 times spread across it: the share of 96 x 96 points of the swab (bilinear between
its vertices) that lie below the tissue's height there now (mean and most), and the stain at the pass's
end (its most and its mean over the swab); then the milliseconds of a pass's stain per soak sample in it
(World.gauze_soak at the pass's end, from an empty cache, over its SOAK_STEP_S steps: per step the swab laid,
its texels' rest points, the blood over them; and the stain's blur once).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from synthsurg.spec import load_preset
from synthsurg.world.soak import SOAK_STEP_S, at_texels
from synthsurg.world.timeline import build_world
from synthsurg.world.tools import GAUZE, GAUZE_GRID, tool_vertices


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="nephrectomy-lowres")
    ap.add_argument("--videos", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    spec = load_preset(args.preset)
    under, soaked, costs = [], [], []
    for video in range(args.videos):
        world = build_world(spec, args.seed, video)
        for i, mesh in enumerate(world.tool_meshes):
            if mesh.kind != GAUZE:
                continue
            tp = world.passes[i]
            shares = []
            for t in np.linspace(tp.start_s, tp.start_s + tp.duration_s, 25):
                v, _ = tool_vertices(mesh, tp, t, lambda x, y: world.surface_z(x, y, t))
                p = at_texels(v, GAUZE_GRID, 96)
                shares.append(float(np.mean(p[:, 2] < world.surface_z(p[:, 0], p[:, 1], t))))
            under += shares
            line = f"video {video} tool {i}: {tp.start_s:5.1f} s + {tp.duration_s:.1f} s; under the tissue " \
                   f"mean {100 * np.mean(shares):.2f} %, most {100 * max(shares):.2f} %"
            if world.blood is not None:
                steps = int(tp.duration_s / SOAK_STEP_S) + 1
                t0 = time.perf_counter()
                stain = world.gauze_soak(tp.start_s + tp.duration_s)
                costs.append((time.perf_counter() - t0) / steps)
                soaked.append(stain.max() > 0.5)
                line += f"; stain at the end: most {stain.max():.2f}, mean {stain.mean():.3f}"
            print(line)
    print(f"{len(under) // 25} swab passes: under the tissue mean {100 * np.mean(under):.2f} %, "
          f"most {100 * max(under, default=0):.2f} %")
    if costs:
        print(f"{sum(soaked)} of {len(soaked)} swabs in bleeding videos soaked (stain over 0.5 somewhere); "
              f"{1000 * np.mean(costs):.1f} ms a soak sample")


if __name__ == "__main__":
    main()
