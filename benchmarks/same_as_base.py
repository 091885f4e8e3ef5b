"""This tree's output against an earlier commit's for the same command: the ground truth byte for byte, and
the images' PSNR (they must keep their quality: at least 40 dB against the base's at the same spp).

    python benchmarks/same_as_base.py --base a3a9d76 [--n 5] [--frames 20] [--preset mixed] [--tracks 64]

Renders `generate.py --n N --videos-per-case 1 ...` in a checkout of --base and in this tree, then per video:
which GT files differ (none may); the PSNR of the rendered frames (the renderer's 8-bit stereo pair, before
the endoscope's effects and H.264) against the base's, the lowest frame's: the criterion (exit status 1 under
--min-psnr); and for information the decoded videos' PSNR. H.264 turns a last-bit change of the input into
different coding decisions, so two encodings of nearly equal frames differ by about their coding noise
(near 40 dB at crf 18): the base's own videos, rendered twice under load, differed that much.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def psnr_db(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else float(10 * np.log10(255.0 ** 2 / mse))


def generate(tree: Path, out: Path, args) -> None:
    cmd = [sys.executable, "generate.py", "--n", str(args.n), "--videos-per-case", "1", "--frames", str(args.frames),
           "--seed", str(args.seed), "--preset", args.preset, "--tracks", str(args.tracks), "--quiet", "--out", str(out)]
    if args.spp:
        cmd += ["--spp", str(args.spp)]
    subprocess.run(cmd, cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)), check=True, stdout=subprocess.DEVNULL)


# renders the first frames of video `index` with the tree's renderer, as render_video sets it up
RENDER = """
import sys, numpy as np
from synthsurg.spec import load_plan
from synthsurg.world.timeline import build_world
from synthsurg.world.rig import ideal_view
from synthsurg.render.renderer import MitsubaRenderer
preset, seed, index, frames, spp, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], sys.argv[6]
overrides = {"video.n_frames": frames, **({"video.spp": int(spp)} if spp != "0" else {})}
spec = load_plan(preset, overrides).spec_for_case(seed, index)
world = build_world(spec, seed, index)
rig = world.rig
views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in ((rig.k_left, rig.d_left), (rig.k_right, rig.d_right)))
r = MitsubaRenderer(world, views, spec.video.spp, "llvm_ad_rgb")
pairs = []
for f in range(frames):
    r.update(world.state(f))
    pairs.append(np.concatenate(r.render_srgb8(f, spec.light.exposure), axis=1))
np.save(out, np.stack(pairs))
"""


def rendered(tree: Path, out: Path, index: int, args) -> np.ndarray:
    subprocess.run([sys.executable, "-c", RENDER, args.preset, str(args.seed), str(index), str(args.frames),
                    str(args.spp or 0), str(out)], cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)), check=True,
                   stderr=subprocess.DEVNULL)
    return np.load(out)


def main() -> int:
    from synthsurg.format.video import read_frames

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True)
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--preset", default="mixed")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--tracks", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-psnr", type=float, default=40.0)
    args = ap.parse_args()
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), args.base], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            generate(base, Path(tmp) / "a", args)
            generate(ROOT, Path(tmp) / "b", args)
            frames = [[rendered(tree, Path(tmp) / f"{name}_{i}.npy", i, args) for name, tree in (("a", base), ("b", ROOT))]
                      for i in range(args.n)]
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
        folders = sorted(p for p in (Path(tmp) / "a" / "test").glob("case_*/*") if p.is_dir())
        print(f"{'video':12s} {'GT files':>9s} {'differ':>7s} {'render PSNR (min frame)':>24s} "
              f"{'video PSNR (min frame, all)':>28s}")
        for fa, (ra, rb) in zip(folders, frames):
            fb = Path(tmp) / "b" / fa.relative_to(Path(tmp) / "a")
            gt = [p.name for p in sorted(fa.iterdir()) if p.name != "video.mp4"]
            differ = [n for n in gt if (fa / n).read_bytes() != (fb / n).read_bytes()]
            va, vb = (np.stack(list(read_frames(f / "video.mp4"))) for f in (fa, fb))
            render = min(psnr_db(x, y) for x, y in zip(ra, rb))
            decoded = min(psnr_db(x, y) for x, y in zip(va, vb))
            bad += bool(differ) or len(va) != len(vb) or render < args.min_psnr
            print(f"{str(fa.relative_to(Path(tmp) / 'a' / 'test')):12s} {len(gt):9d} {len(differ):7d} {render:24.1f} "
                  f"{decoded:16.1f} {psnr_db(va, vb):11.1f}" + (f"  differ: {', '.join(differ)}" if differ else ""))
    print(f"{bad} videos FAIL" if bad else f"OK: GT byte-identical, every rendered frame's PSNR at least {args.min_psnr} dB")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
