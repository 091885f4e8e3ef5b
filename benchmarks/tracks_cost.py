"""Cost of point tracks: one video rendered with --tracks 0 and with --tracks N (default 2048), alternating,
in the same run: seconds per stereo frame of the frame loop, the track-sampling pre-pass, and the ratio.

    python benchmarks/tracks_cost.py [--preset default] [--resolution 400x320] [--frames 40] [--tracks 2048]

Target (issue 14): 2,048 tracks under 1.3x the frame time of none.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from synthsurg.outputs import VideoOutputs
from synthsurg.spec import load_preset
from synthsurg.stages import render_video


def timed(spec, n_tracks: int, variant: str) -> tuple[float, float, int]:
    """(whole video s, frame loop s from the first frame's end, frames in the loop)."""
    stamps = []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        render_video(spec, 0, 0, Path(tmp) / "1", "case_1_1", VideoOutputs(variant=variant, n_tracks=n_tracks),
                     on_frames=lambda n: stamps.append(time.perf_counter()))
        whole = time.perf_counter() - t0
    return whole, stamps[-1] - stamps[0], len(stamps) - 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--resolution", default="400x320")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--tracks", type=int, default=2048)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--variant", default="auto")
    args = ap.parse_args()
    w, h = (int(x) for x in args.resolution.split("x"))
    spec = load_preset(args.preset, {"video.width_px": w, "video.height_px": h, "video.n_frames": args.frames})
    best = {}
    for _ in range(args.rounds):
        for n in (0, args.tracks):
            whole, loop, frames = timed(spec, n, args.variant)
            print(f"tracks {n:5d}: whole video {whole:6.2f} s, frame loop {loop / frames * 1000:6.1f} ms/frame")
            best[n] = min(best.get(n, (whole, loop / frames)), (whole, loop / frames))
    (w0, f0), (wn, fn) = best[0], best[args.tracks]
    print(f"{args.resolution} {spec.name}, {args.frames} frames, best of {args.rounds}: frame time ratio "
          f"{fn / f0:.3f} ({args.tracks} tracks vs none), whole-video ratio {wn / w0:.3f}")


if __name__ == "__main__":
    main()
