"""Image statistics of a SurgT-format dataset's left views against a real endoscopic clip.

Each statistic (synthsurg/surgt/image_stats.py: luma, CIELAB a*/b*, highlights, red share, Sobel
gradient, spectral slope) is taken on the LEFT view, unrectified, rescaled to 640 px width, at the
chosen frames of every video (a video's value: the mean over its frames), and on the real clip's left
half at all its frames. Prints real, ours (mean over videos, min-max), ours/real (or, for the signed
a* and b*, the difference and relative error) and whether ours is within 20 % of real.

    python benchmarks/realism.py DATASET [--frames 0,50,100,150] [--videos N] \
        [--real PATH] [--sheet sheet.png] [--json realism.json]

The real clip defaults to the repository's copy of it (tests/format/real_clip, with its NOTICE).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2 as cv
import numpy as np
import yaml

from synthsurg.errors import InputError
from synthsurg.format.surgt import read_config, read_info
from synthsurg.format.video import read_frames, split_stereo
from synthsurg.surgt.image_stats import STAT_NAMES, WIDTH_PX, image_stats

REPO = Path(__file__).resolve().parents[1]
DEFAULT_REAL = REPO / "tests" / "format" / "real_clip"  # the SurgT labelling tool's sample clip (its NOTICE.md)
WITHIN = 0.20
SIGNED = {"lab_a_mean", "lab_b_mean"}  # reported as a difference; the rest as a ratio
PCT = {"specular_fraction", "red_dominant_fraction"}  # printed in %
LABEL = {"luma_mean": "luma mean (0-255)", "luma_std": "luma std (0-255)", "lab_a_mean": "a* mean",
         "lab_b_mean": "b* mean", "specular_fraction": "specular %", "red_dominant_fraction": "red-dominant %",
         "grad_mean": "Sobel grad mean", "spectral_slope": "spectral slope"}
MAX_SHEET_BYTES = 1_500_000


def bgr_frames_at(path: Path, picks: set[int]) -> dict[int, np.ndarray]:
    """{index: decoded BGR frame} for the indices in picks that the video has (one decode, stops early)."""
    out = {}
    if not picks:
        return out
    for f, frame in enumerate(read_frames(path)):
        if f in picks:
            out[f] = frame
        if f >= max(picks):
            break
    return out


def rgb(bgr: np.ndarray) -> np.ndarray:
    return cv.cvtColor(bgr, cv.COLOR_BGR2RGB)


def mean_stats(parts: list[dict]) -> dict:
    return {k: float(np.mean([p[k] for p in parts])) for k in parts[0]}


def real_left_views(real: Path) -> list[np.ndarray]:
    """Left halves (BGR) of every frame of the real side-by-side clip (a folder holding video.mp4, or the file)."""
    video = real / "video.mp4" if real.is_dir() else real
    if not video.is_file():
        raise InputError(f"{video}: real clip not found (give --real FOLDER or FILE)")
    frames = list(read_frames(video))
    if not frames:
        raise InputError(f"{video}: no frames decoded")
    return [f[:, : f.shape[1] // 2] for f in frames]


def case_names(dataset: Path) -> dict[str, str]:
    """{case: preset name} from the dataset's spec.yaml when it has one (synthsurg datasets)."""
    spec = dataset / "spec.yaml"
    if not spec.is_file():
        return {}
    d = yaml.safe_load(spec.read_text()) or {}
    return {c: v.get("name", "") for c, v in d.items() if isinstance(v, dict)}


def dataset_left_views(dataset: Path, frames: list[int], n_videos: int | None, subset: str | None):
    """[(label, group, {frame: left BGR view})] per video of the dataset, in config order, the first n_videos;
    group: the video's preset name, or (subset, case) where the dataset names none (the contact sheet's rows)."""
    cfg = dataset / "config.yaml" if dataset.is_dir() else dataset
    if not cfg.is_file():
        raise InputError(f"{cfg}: dataset not found (give a dataset folder or its config.yaml)")
    config = read_config(cfg)
    names = case_names(cfg.parent)
    videos = [(s.name, v) for s in config.subsets for v in s.videos if subset is None or s.name == subset]
    if not videos:
        raise InputError(f"{cfg}: no videos" + (f" in subset {subset!r}" if subset else ""))
    out = []
    for sub, v in videos[:n_videos]:
        info = read_info(v.path / "info.yaml")
        views = {f: split_stereo(im, info.video_stack, info.width_px, info.height_px)[0]
                 for f, im in bgr_frames_at(v.path / "video.mp4", set(frames)).items()}
        if not views:
            raise InputError(f"{v.path}: none of frames {frames} in the video")
        label = f"{sub}/{v.case}/{v.video}" + (f" {names[v.case]}" if names.get(v.case) else "")
        out.append((label, names.get(v.case) or (sub, v.case), views))
    return out


def compare(real: dict, ours: list[dict]) -> list[dict]:
    """One row per statistic: real, ours mean/min/max, ratio or difference, relative error, within 20 %."""
    rows = []
    for k in STAT_NAMES:
        vals = np.array([o[k] for o in ours])
        r, m = real[k], float(np.mean(vals))
        rel = (m - r) / abs(r) if r != 0 else float("inf")
        rows.append({"stat": k, "real": r, "ours": m, "ours_min": float(vals.min()), "ours_max": float(vals.max()),
                     "ratio": None if k in SIGNED else (m / r if r != 0 else float("inf")),
                     "diff": m - r, "rel_err": rel, "within": bool(abs(rel) <= WITHIN)})
    return rows


def table(rows: list[dict], n_videos: int, n_frames: int, width_px: int = WIDTH_PX) -> str:
    def fmt(k, x):
        return f"{100 * x:.2f}" if k in PCT else f"{x:.2f}"

    out = [f"{'statistic':<24}{'real':>9}{'ours':>9}{'ours min..max':>17}  {'ours vs real':<26}{'within 20%':>10}"]
    for r in rows:
        k = r["stat"]
        vs = (f"diff {r['diff']:+.2f} ({100 * r['rel_err']:+.0f} %)" if r["ratio"] is None
              else f"ratio {r['ratio']:.2f}")
        name = f"Sobel grad mean @{width_px}px" if k == "grad_mean" else LABEL[k]
        out.append(f"{name:<24}{fmt(k, r['real']):>9}{fmt(k, r['ours']):>9}"
                   f"{fmt(k, r['ours_min']) + '..' + fmt(k, r['ours_max']):>17}  {vs:<26}{'yes' if r['within'] else 'no':>10}")
    out.append(f"within 20 %: {sum(r['within'] for r in rows)} of {len(rows)}  "
               f"(ours: {n_videos} videos x up to {n_frames} frames)")
    return "\n".join(out)


def tile(bgr: np.ndarray, height_px: int, text: str) -> np.ndarray:
    h, w = bgr.shape[:2]
    t = cv.resize(bgr, (max(1, round(w * height_px / h)), height_px), interpolation=cv.INTER_AREA)
    for i, line in enumerate(text.split("\n")):
        for colour, thick in (((0, 0, 0), 3), ((255, 255, 255), 1)):
            cv.putText(t, line, (4, 14 + 14 * i), cv.FONT_HERSHEY_SIMPLEX, 0.4, colour, thick, cv.LINE_AA)
    return t


def contact_sheet(rows: list[tuple[str, list[tuple[int, np.ndarray]]]], height_px: int) -> np.ndarray:
    """Rows of labelled tiles (label, [(frame, BGR view)]), each tile height_px high, padded to one width."""
    lines = [np.concatenate([tile(im, height_px, label.replace(" ", "\n") + f"\nf{f}" if i == 0 else f"f{f}")
                             for i, (f, im) in enumerate(views)], axis=1) for label, views in rows]
    width = max(x.shape[1] for x in lines)
    return np.concatenate([np.pad(x, ((0, 2), (0, width - x.shape[1]), (0, 0))) for x in lines], axis=0)


def write_sheet(path: Path, rows, height_px: int) -> int:
    """Write the sheet as PNG, shrinking the tiles until the file is under MAX_SHEET_BYTES; its tile height."""
    while True:
        ok, buf = cv.imencode(".png", contact_sheet(rows, height_px), [cv.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise InputError(f"{path}: cannot encode PNG")
        if len(buf) <= MAX_SHEET_BYTES or height_px <= 40:
            path.write_bytes(buf.tobytes())
            return height_px
        height_px = int(height_px * 0.85)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dataset", type=Path, help="a SurgT-format dataset folder or its config.yaml")
    ap.add_argument("--real", type=Path, default=DEFAULT_REAL, help=f"real clip folder or video (default {DEFAULT_REAL})")
    ap.add_argument("--frames", default="0,50,100,150", help="frame indices of each video (default 0,50,100,150)")
    ap.add_argument("--videos", type=int, default=None, help="only the first N videos")
    ap.add_argument("--subset", default=None, help="only this subset (default: all)")
    ap.add_argument("--sheet", type=Path, default=None, help="write a contact sheet PNG here")
    ap.add_argument("--tile-height", type=int, default=160, help="contact sheet tile height in px")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    ap.add_argument("--width", type=int, default=WIDTH_PX,
                    help=f"common width in px every view is rescaled to (default {WIDTH_PX}; a width no wider "
                         "than the narrowest video compares gradients and spectra without enlarging)")
    args = ap.parse_args(argv)
    try:
        frames = sorted({int(x) for x in args.frames.split(",") if x.strip()})
        if not frames or frames[0] < 0:
            raise ValueError
    except ValueError:
        print(f"error: --frames {args.frames!r}: expected comma-separated frame indices >= 0", file=sys.stderr)
        return 2
    try:
        real_views = real_left_views(args.real)
        videos = dataset_left_views(args.dataset, frames, args.videos, args.subset)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    real_per_frame = [image_stats(rgb(v), args.width) for v in real_views]
    real = mean_stats(real_per_frame)
    per_video = [(label, mean_stats([image_stats(rgb(v), args.width) for v in views.values()])) for label, _, views in videos]
    ours = [s for _, s in per_video]
    for label, _, views in videos:
        missing = [f for f in frames if f not in views]
        if missing:
            print(f"warning: {label}: frames {missing} are past the video's end, left out", file=sys.stderr)
    up = [label for label, s in per_video if s["upscaled"]] + (["real clip"] if real["upscaled"] else [])
    if up:
        print(f"warning: narrower than {args.width} px, enlarged: {', '.join(up)}; their gradient and spectral "
              "figures come partly from the interpolation and are not a fair comparison", file=sys.stderr)
    rows = compare(real, ours)
    rh, rw = real_views[0].shape[:2]
    print(f"real: {args.real} (left {rw}x{rh}, {len(real_views)} frames); ours: {args.dataset} "
          f"(left views, frames {','.join(map(str, frames))}); all rescaled to {args.width} px wide")
    print(table(rows, len(ours), len(frames), args.width))

    if args.sheet:
        picks = np.linspace(0, len(real_views) - 1, min(len(frames), len(real_views))).round().astype(int)
        first = {}  # one row per preset (per case where the dataset names none): its first video
        for label, group, views in videos:
            first.setdefault(group, (label, sorted(views.items())))
        sheet_rows = list(first.values())
        sheet_rows.append(("real", [(int(i), real_views[i]) for i in picks]))
        h = write_sheet(args.sheet, sheet_rows, args.tile_height)
        print(f"contact sheet: {args.sheet} ({len(sheet_rows)} rows, tiles {h} px high, "
              f"{args.sheet.stat().st_size / 1e6:.2f} MB)")
    if args.json:
        out = {"real_path": str(args.real), "dataset": str(args.dataset), "frames": frames, "width_px": args.width,
               "real": real, "real_per_frame": real_per_frame,
               "videos": {label: s for label, s in per_video}, "rows": rows,
               "n_within": sum(r["within"] for r in rows)}
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
