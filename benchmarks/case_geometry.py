"""The SurgT paper's geometric case statistics of a preset's videos from their labels alone, without rendering.

Each video's world and keypoint draws are those `generate.py` makes; the labels need only the ray casts
(`stages.labels_only`), so a video costs about a minute here instead of the 10-40 minutes of a render and a
CSRT run. It gives what `stats` computes from the ground truth alone - 2D and 3D speed, distance range,
ignore share and discontinuities - per video and their mean (the paper's value in brackets).
NCC and the tracker scores need the images: `presets_vs_paper.py`. Differences from `stats` on the rendered
dataset: only the last digits of the 3D figures (Q here comes from the calibration before it is written).

    python benchmarks/case_geometry.py --presets beating-heart --frames 750 --videos 8 [--seed 0] [--paper PATH]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import yaml

from synthsurg.format.rectify import stereo_rectify
from synthsurg.render.renderer import MitsubaRenderer
from synthsurg.spec import load_preset
from synthsurg.stages import MAX_DRAWS, draw, keep, labels_only, scorable, scored_frames_needed
from synthsurg.surgt.stats import geometry_stats
from synthsurg.truth.video_truth import VideoTruth
from synthsurg.world.rig import ideal_view
from synthsurg.world.timeline import build_world

from presets_vs_paper import MATCH, PAPER  # each preset's SurgT case (this folder is on the path of its scripts)

STATS = ("vel_2d_px_per_frame", "vel_3d_mm_per_frame", "distance_range_mm", "ignore_pct", "discontinuities")


def video_geometry(spec, seed: int, index: int) -> tuple[dict, int]:
    """Video `index`'s keypoint 0 statistics and the draw it was found in, as generate.py would draw it."""
    world = build_world(spec, seed, index)
    rig = world.rig
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in ((rig.k_left, rig.d_left),
                                                                          (rig.k_right, rig.d_right)))
    renderer = MitsubaRenderer(world, views, 1, "auto")
    for attempt in range(MAX_DRAWS):
        points, smoke = draw(world, renderer, rect, 1, seed, index, attempt)
        if not points:  # as generate.py: a failed video
            raise SystemExit(f"{spec.name} video {index}: no keypoint on visible tissue in frame 0")
        keypoints = keep(spec, labels_only(world, renderer, VideoTruth(world, rect, points, smoke, None)), 1)
        if scorable(keypoints, scored_frames_needed(spec)):
            return geometry_stats([kf.gt() for kf in keypoints[0].frames], rect.q), attempt
    raise SystemExit(f"{spec.name} video {index}: no scorable draw in {MAX_DRAWS}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", nargs="+", default=list(MATCH))
    ap.add_argument("--frames", type=int, default=750)
    ap.add_argument("--videos", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--paper", type=Path, default=PAPER, help="the paper's figures (default: %(default)s)")
    args = ap.parse_args()
    paper = yaml.safe_load(args.paper.read_text())
    print("| preset | video | " + " | ".join(STATS) + " | draw | s |")
    print("|---" * (len(STATS) + 4) + "|")
    for name in args.presets:
        spec = load_preset(name, {"video.n_frames": args.frames})
        rows = []
        for i in range(args.videos):
            t0 = time.perf_counter()
            st, attempt = video_geometry(spec, args.seed, i)
            rows.append(st)
            print(f"| {name} | {i + 1} | " + " | ".join(f"{st[k]:.2f}" for k in STATS)
                  + f" | {attempt + 1} | {time.perf_counter() - t0:.0f} |", flush=True)
        ref = paper["dataset_characteristics"][MATCH[name][0]][MATCH[name][1]] if paper and name in MATCH else {}
        cells = [f"{np.nanmean([r[k] for r in rows]):.2f}" + (f" ({ref[k]})" if k in ref else "") for k in STATS]
        print(f"| **{name}** | mean of {len(rows)} | " + " | ".join(cells) + " | | |", flush=True)


if __name__ == "__main__":
    main()
