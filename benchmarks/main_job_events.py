"""The event types the main job's videos carry, from their labels alone (no image rendered).

Each video's world and keypoint draws are those `generate.py` makes (`stages.drawn_labels`: the labels need
only the ray casts), so this tells in minutes rather than hours whether `python generate.py --n 50` labels
every event type of the taxonomy (format/events.py), and in how many videos each occurs.

    python benchmarks/main_job_events.py [--n 50] [--seed 0] [--preset mixed] [--videos 48 49]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

from synthsurg.format.events import EVENT_TYPES
from synthsurg.pipeline import jobs
from synthsurg.spec import load_plan
from synthsurg.stages import drawn_labels


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--preset", default="mixed")
    ap.add_argument("--videos", type=int, nargs="*", help="only these video indices (0-based)")
    args = ap.parse_args()
    plan = load_plan(args.preset)
    videos: Counter = Counter()
    frames: Counter = Counter()
    t_all = time.perf_counter()
    for job in jobs(args.n, 4):
        if args.videos and job.index not in args.videos:
            continue
        t0 = time.perf_counter()
        spec = plan.spec_for_case(args.seed, job.case_index)
        per_frame = Counter(t for kp in drawn_labels(spec, args.seed, job.index) for ts in kp.event_types for t in ts)
        videos.update(per_frame.keys())
        frames.update(per_frame)
        print(f"{job.case}/{job.video} ({spec.name}): " + ", ".join(f"{t} {per_frame[t]}" for t in EVENT_TYPES
                                                                   if per_frame[t]) + f"  [{time.perf_counter() - t0:.0f} s]",
              flush=True)
    print("videos with each event type (frames): " + ", ".join(f"{t} {videos[t]} ({frames[t]})" for t in EVENT_TYPES)
          + f"; {time.perf_counter() - t_all:.0f} s")
    missing = [t for t in EVENT_TYPES if not videos[t]]
    print("every event type occurs" if not missing else f"missing: {', '.join(missing)}")


if __name__ == "__main__":
    main()
