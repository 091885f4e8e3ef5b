"""H.264 quality of a preset against a real SurgT-format clip: bits per pixel at several CRFs.

Renders `--frames` frames of a preset at its native resolution (losslessly, crf 0), re-encodes them
at each CRF as the generator does, and prints bits per pixel and PSNR against the lossless frames,
next to the bits per pixel of the real clip (same layout: stacked views).

    python benchmarks/h264_quality.py --real tests/format/real_clip/video.mp4 \
        [--preset rigid-cadaver] [--frames 20] [--crf 18 23 28]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from synthsurg.pipeline import generate
from synthsurg.spec import load_preset
from synthsurg.format.video import StereoVideoWriter, read_frames


def bits_per_pixel(path: Path) -> tuple[float, int]:
    frames = list(read_frames(path))
    h, w = frames[0].shape[:2]
    return path.stat().st_size * 8 / (len(frames) * w * h), len(frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--real", type=Path, required=True)
    ap.add_argument("--preset", default="rigid-cadaver")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--crf", type=int, nargs="+", default=[14, 18, 23, 28])
    args = ap.parse_args()
    real_bpp, n_real = bits_per_pixel(args.real)
    print(f"real clip {args.real}: {real_bpp:.3f} bits/pixel ({n_real} frames)")
    root = Path(tempfile.mkdtemp())
    spec = load_preset(args.preset, {"video.n_frames": args.frames, "video.crf": 0})
    generate(spec, root / "ds", n=1, seed=0, progress=False)
    lossless = list(read_frames(root / "ds/test/case_1/1/video.mp4"))
    h, w = lossless[0].shape[:2]
    print(f"{args.preset} at {spec.video.width_px}x{spec.video.height_px}, x264 preset {spec.video.x264_preset}:")
    for crf in args.crf:
        path = root / f"crf{crf}.mp4"
        writer = StereoVideoWriter(path, w, h, spec.video.fps_hz, crf=crf, preset=spec.video.x264_preset)
        for f in lossless:
            writer.write(f)
        writer.close()
        decoded = list(read_frames(path))
        mse = np.mean([np.mean((a.astype(np.float64) - b) ** 2) for a, b in zip(lossless, decoded)])
        bpp, _ = bits_per_pixel(path)
        print(f"  crf {crf:>2}: {bpp:.3f} bits/pixel, PSNR {10 * np.log10(255 ** 2 / mse):.1f} dB")


if __name__ == "__main__":
    main()
