"""Report speed: `python -m synthsurg report` for 3 trackers over a 50-video subset, without overlays.

Builds a toy dataset shaped like the main job (50 videos of 200 frames in 13 cases, an anchor every 50
frames; no rendering needed), scores three trackers with `evaluate --json` (the oracle, one that jumps
off the target at frame 120, one that drops 30 % of its boxes), then times the report of the three result
files. The report reads only the JSON, so its cost does not depend on the tracker or the video size.

    python benchmarks/report_speed.py [--videos 50] [--frames 200] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from synthsurg.cli import main as cli
from synthsurg.report.build import build_report
from synthsurg.surgt.toy import moving_gt, write_dataset

TRACKERS = ("oracle", "oracle-drift=120", "oracle-dropout=0.3")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--videos", type=int, default=50)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--out", type=Path, help="keep the report here (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        n = args.frames
        anchors = [list(range(0, n - 20, 50))]
        root = write_dataset(tmp / "toy", {
            (f"case_{i // 4 + 1}", str(i % 4 + 1)): ([moving_gt(n, shift_px=0, u0=60, v0=40)], anchors)
            for i in range(args.videos)}, width_px=160, height_px=96, shift_px=0)
        results = []
        t0 = time.perf_counter()
        for t in TRACKERS:
            out = tmp / f"{t}.json"
            assert cli(["evaluate", str(root), "--tracker", t, "--json", str(out), "--quiet"]) == 0
            results.append(out)
        t_eval = time.perf_counter() - t0
        size_mb = sum(p.stat().st_size for p in results) / 1e6
        t0 = time.perf_counter()
        page, _ = build_report(results, args.out or tmp / "report")
        t_report = time.perf_counter() - t0
        print(f"{args.videos} videos x {n} frames, {len(anchors[0])} anchors each, trackers {', '.join(TRACKERS)}")
        print(f"  evaluate --json, 3 trackers: {t_eval:7.1f} s  ({size_mb:.1f} MB of JSON)")
        print(f"  report, no overlays:         {t_report:7.1f} s  (target: under 60 s)")


if __name__ == "__main__":
    main()
