"""A short clip's per-video set-up against an earlier commit, side by side in one run: the world and the Mitsuba
scene of each video (stages._scene: textures, charts, meshes, cull, materials, upload), per preset of the mix,
in a checkout of --base and in this tree, alternating, --rounds times. Prints each preset's mean set-up (wall
and CPU seconds a video) and the ratio this / base.

    python benchmarks/setup_ab.py --base REV [--videos 6] [--rounds 3] [--frames 48] [--resolution 224x176]

Each run is a fresh process that makes one untimed scene first (the imports and first uses, once per process).
The share of a clip the set-up takes is stage_times.py's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def child(args) -> None:
    """In the tree on sys.path: {preset: [(wall s, cpu s) per video]} as JSON on stdout."""
    sys.path.insert(0, os.environ["TREE"])
    from synthsurg.render.mitsuba_env import import_mitsuba

    import_mitsuba("llvm_ad_rgb")
    from synthsurg import stages
    from synthsurg.spec import load_plan

    w, h = (int(x) for x in args.resolution.split("x"))
    plan = load_plan("mixed", {"video.n_frames": args.frames, "video.width_px": w, "video.height_px": h,
                               "video.spp": 1})
    stages._scene(plan.choices[0], args.seed, 10_000, 1, "llvm_ad_rgb")
    out = {}
    for spec in plan.choices:
        times = []
        for i in range(args.videos):
            t0, c0 = time.perf_counter(), time.process_time()
            stages._scene(spec, args.seed, i, 1, "llvm_ad_rgb")
            times.append((time.perf_counter() - t0, time.process_time() - c0))
        out[spec.name] = times
    print(json.dumps(out))


def run_once(tree: Path, args) -> dict:
    cmd = [sys.executable, __file__, "--child", "--videos", str(args.videos), "--frames", str(args.frames),
           "--resolution", args.resolution, "--seed", str(args.seed)]
    done = subprocess.run(cmd, env=dict(os.environ, TREE=str(tree)), cwd=tree, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{tree}: {done.stderr[-500:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", help="the git revision to compare with (required but in --child)")
    ap.add_argument("--videos", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--resolution", default="224x176")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args)
    if not args.base:
        ap.error("--base is required")
    runs = {"base": [], "this": []}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), args.base], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for r in range(args.rounds):
                for name, tree in (("base", base), ("this", ROOT)):
                    runs[name].append(run_once(tree, args))
                    total = sum(w for v in runs[name][-1].values() for w, _ in v)
                    print(f"round {r + 1} {name:4s}: {total:6.2f} s of set-up", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)

    def mean(name: str, preset: str | None, k: int) -> float:
        xs = [t[k] for run in runs[name] for p, v in run.items() if preset in (None, p) for t in v]
        return sum(xs) / len(xs)

    print(f"\nset-up a video, {args.videos} videos per preset x {args.rounds} rounds, {args.resolution}, "
          f"{args.frames} frames; base {args.base}")
    print(f"{'preset':20s} {'base wall':>10s} {'this wall':>10s} {'ratio':>6s} {'base cpu':>9s} {'this cpu':>9s}")
    for preset in [*runs["this"][0], None]:
        bw, tw, bc, tc = (mean(n, preset, k) for k, n in ((0, "base"), (0, "this"), (1, "base"), (1, "this")))
        print(f"{preset or 'all presets':20s} {bw:9.3f}s {tw:9.3f}s {tw / bw:6.3f} {bc:8.3f}s {tc:8.3f}s")


if __name__ == "__main__":
    main()
