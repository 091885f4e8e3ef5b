"""The main job's speed and memory against an earlier commit, side by side in one run: a small main job
(`generate.py --n N --frames F --videos-per-case V`, mixed preset: N videos, V per case, each case its own preset of
the mix) in a checkout of --base and in this tree, alternating, --rounds times. Prints each run's wall time and peak
memory (the child's max RSS) and the ratios. The main job itself is `--n 50 --videos-per-case 4 --frames 200`.

    python benchmarks/ab_main_job.py --base d368e52 [--n 4] [--videos-per-case 1] [--frames 60] [--rounds 2] [--seed 0]
        [--resolution WxH] [--spp N] [--tracks N]

The short clips of pretraining: `--n 10 --frames 48 --resolution 224x176 --spp 1 --tracks 256` (videos/min printed).

Target: ratio of wall times (this tree / base) <= 1.0 within the rounds' spread.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(tree: Path, out: Path, args) -> tuple[float, float]:
    """Wall seconds and peak RSS (MB) of one main job in `tree`."""
    cmd = [sys.executable, "generate.py", "--n", str(args.n), "--frames", str(args.frames), "--seed", str(args.seed),
           "--videos-per-case", str(args.videos_per_case), "--out", str(out)]
    for flag in ("resolution", "spp", "tracks"):
        if getattr(args, flag) is not None:
            cmd += [f"--{flag}", str(getattr(args, flag))]
    env = dict(os.environ, PYTHONPATH=str(tree))
    with tempfile.TemporaryFile() as err:  # a file, not a pipe: a pipe nobody reads blocks the progress bar's writes
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            err.seek(0)
            raise SystemExit(f"{tree}: generate.py failed: {err.read().decode()[-500:]}")
    return wall, usage.ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, help="the git revision to compare with")
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--videos-per-case", type=int, default=1)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolution", help="WxH of one view (default: the presets')")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--tracks", type=int)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), args.base], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            rows = {"base": [], "this": []}
            for r in range(args.rounds):
                for name, tree in (("base", base), ("this", ROOT)):
                    wall, rss = run_once(tree, Path(tmp) / f"{name}_{r}", args)
                    rows[name].append((wall, rss))
                    print(f"round {r + 1} {name:4s}: {wall:7.1f} s, peak {rss:6.0f} MB", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
    mean = {k: [sum(x[i] for x in v) / len(v) for i in range(2)] for k, v in rows.items()}
    print(f"\n{args.n} mixed videos ({args.videos_per_case} per case) x {args.frames} frames, {args.rounds} rounds; "
          f"base {args.base}")
    print(f"wall: base {mean['base'][0]:.1f} s, this {mean['this'][0]:.1f} s, ratio {mean['this'][0] / mean['base'][0]:.3f}")
    print(f"videos/min: base {60 * args.n / mean['base'][0]:.1f}, this {60 * args.n / mean['this'][0]:.1f}")
    print(f"peak: base {mean['base'][1]:.0f} MB, this {mean['this'][1]:.0f} MB, ratio {mean['this'][1] / mean['base'][1]:.3f}")


if __name__ == "__main__":
    main()
