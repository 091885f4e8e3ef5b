"""Evaluator speed: decode-and-rectify once per video (ours) vs once per anchor (the reference's way),
and videos scored one after another (--jobs 1) vs in parallel processes (--jobs N, default: the cores).

Builds a toy dataset (translating texture, exactly rectified rig; no rendering needed) unless a
dataset folder is given, scores it each way with the same tracker in one run, checks the scores
agree, and prints the times and their ratios.

    python benchmarks/evaluate_speed.py [--dataset PATH] [--tracker oracle] [--frames 500] [--jobs N]
                                        [--no-per-anchor]

The per-anchor baseline here skips rectifying frames before each anchor, which the reference tool
does not, so the printed ratio understates the gain over the real tool.
"""

from __future__ import annotations

import argparse
import functools
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

from synthsurg.surgt import metrics as m
from synthsurg.format.surgt import read_config
from synthsurg.surgt.protocol import KeypointResult, VideoResult, evaluate_video
from synthsurg.parallel import default_jobs
from synthsurg.surgt.report import dumps, evaluate_subset, summarise, to_json
from synthsurg.surgt.toy import moving_gt, write_dataset
from synthsurg.trackers import get_tracker


def per_anchor(config, subset, factory) -> list[VideoResult]:
    """Score each (keypoint, anchor) with its own decode of the video, then merge as usual."""
    videos = []
    for entry in subset.videos:
        kps = []
        for k, anchors in enumerate(entry.anchors):
            parts = [evaluate_video(entry, factory, config.results, config.is_to_rectify, only=(k, i)).keypoints[k]
                     for i in range(len(anchors))]
            stats = tuple(p.anchor_stats[0] for p in parts)
            kps.append(KeypointResult(k, tuple(anchors), stats, m.merge_stats(stats),
                                      tuple(s for p in parts for s in p.subsequences)))
        videos.append(VideoResult(entry.case, entry.video, tuple(kps), m.merge_stats([k.stats for k in kps]), (), 0))
    return videos


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, help="a SurgT dataset folder (default: build a toy one)")
    ap.add_argument("--tracker", default="oracle")
    ap.add_argument("--frames", type=int, default=500, help="frames per toy video")
    ap.add_argument("--videos", type=int, default=3)
    ap.add_argument("--resolution", default="640x512")
    ap.add_argument("--jobs", type=int, default=default_jobs(), help="processes of the parallel run (default: cores)")
    ap.add_argument("--no-per-anchor", action="store_true", help="skip the reference-style baseline")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.dataset
        if root is None:
            w, h = (int(x) for x in args.resolution.split("x"))
            n = args.frames
            anchors = [list(range(0, n - 20, 38))]  # 13 anchors on 500 frames: SurgT's mean per video
            root = write_dataset(Path(tmp) / "toy", {
                (f"case_{i // 2 + 1}", str(i % 2 + 1)): ([moving_gt(n, shift_px=0, u0=w // 2, v0=h // 2)], anchors)
                for i in range(args.videos)}, width_px=w, height_px=h, shift_px=0)
        config = read_config(root / "config.yaml")
        factory = get_tracker(args.tracker)
        n_anchors = sum(len(a) for s in config.subsets for v in s.videos for a in v.anchors)
        for subset in (s for s in config.subsets if s.is_to_evaluate):
            t0 = time.perf_counter()
            ours = [evaluate_video(v, factory, config.results, config.is_to_rectify) for v in subset.videos]
            t_ours = time.perf_counter() - t0
            a = summarise(subset, ours).scores
            n_frames = sum(v.n_frames_decoded for v in ours)
            print(f"subset {subset.name}: {len(subset.videos)} videos, {n_anchors} anchors, {n_frames} frames, "
                  f"tracker {factory.name}")
            if not args.no_per_anchor:
                t0 = time.perf_counter()
                base = per_anchor(config, subset, factory)
                t_base = time.perf_counter() - t0
                same = asdict(a) == asdict(summarise(subset, base).scores)
                print(f"  per-anchor decode (reference style): {t_base:8.2f} s")
            print(f"  decode once per video (synthsurg):   {t_ours:8.2f} s  (--jobs 1)")
            if not args.no_per_anchor:
                print(f"  speed-up: {t_base / t_ours:.1f}x; identical scores: {same} (EAO {a.eao:.6f})")
            t0 = time.perf_counter()
            par = evaluate_subset(config, subset, functools.partial(get_tracker, args.tracker), jobs=args.jobs)
            t_par = time.perf_counter() - t0
            same_bits = dumps(to_json([par])) == dumps(to_json([summarise(subset, ours)]))
            print(f"  {args.jobs} processes (--jobs {args.jobs}):        {t_par:8.2f} s  (process start included)")
            print(f"  speed-up of --jobs {args.jobs} over --jobs 1: {t_ours / t_par:.2f}x; "
                  f"identical JSON: {same_bits}")


if __name__ == "__main__":
    main()
