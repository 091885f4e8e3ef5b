"""Makes docs/preview.png, the README's picture: one small video of each case preset, rendered and previewed
with `python -m synthsurg preview`, then three of each contact sheet's left views in one PNG.

    python docs/make_preview.py [--work DIR] [--out docs/preview.png]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2 as cv
import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's synthsurg
from synthsurg.surgt.preview import GREEN, ORANGE, RED  # noqa: E402

# preset -> (view size, the contact sheet's tiles shown: 12 frames spread over the video, two per row)
SHOWN = {"rigid-cadaver": ("320x256", (0, 6, 11)), "kidney-probe": ("320x256", (3, 6, 7)),
         "nephrectomy-lowres": ("384x216", (0, 6, 7)), "beating-heart": ("320x256", (0, 3, 6)),
         "handheld-abdomen": ("400x160", (4, 6, 9))}
SHEET_ROWS, TILE_W = 6, 800  # synthsurg.surgt.preview.contact_sheet's defaults: 2 columns of 800 px pairs
# the palette's exact entries (RGB): preview's GT colours and the label's white
BOX_COLOURS = [c for bgr in (GREEN, ORANGE, RED, (255, 255, 255)) for c in bgr[::-1]]


def row(sheet: np.ndarray, name: str, tiles: tuple[int, ...]) -> np.ndarray:
    h = sheet.shape[0] // SHEET_ROWS
    views = [np.pad(sheet[(i // 2) * h:(i // 2 + 1) * h, (i % 2) * TILE_W:(i % 2) * TILE_W + TILE_W // 2],
                    ((0, 3), (0, 3), (0, 0))) for i in tiles]  # the left view of each pair, 3 px apart
    out = np.concatenate(views, 1)
    for colour, thick in (((0, 0, 0), 4), ((255, 255, 255), 2)):
        cv.putText(out, name, (8, 22), cv.FONT_HERSHEY_SIMPLEX, 0.65, colour, thick, cv.LINE_AA)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=None, help="where the videos are rendered (default: a temp dir)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "preview.png")
    ap.add_argument("--width", type=int, default=900)
    ap.add_argument("--colours", type=int, default=120, help="palette size (keeps the PNG small)")
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp())
    rows = []
    for name, (size, tiles) in SHOWN.items():
        data, prev = work / name, work / f"preview_{name}"
        run = [sys.executable, "-m", "synthsurg"]
        subprocess.run([*run, "generate", "--preset", name, "--n", "1", "--videos-per-case", "1", "--frames", "120",
                        "--resolution", size, "--spp", "2", "--quiet", "--out", str(data)], check=True)
        subprocess.run([*run, "preview", str(data), "--out", str(prev)], check=True, capture_output=True)
        rows.append(row(cv.imread(str(prev / "test" / "case_1" / "1" / "preview_sheet.png")), name, tiles))
    sheet = np.concatenate(rows, 0)[:-3, :-3]
    sheet = cv.resize(sheet, (args.width, round(sheet.shape[0] * args.width / sheet.shape[1])),
                      interpolation=cv.INTER_AREA)
    img = Image.fromarray(np.ascontiguousarray(sheet[..., ::-1]))
    palette = img.quantize(colors=args.colours, method=Image.Quantize.MEDIANCUT).getpalette()[:3 * args.colours]
    palette += BOX_COLOURS
    pal = Image.new("P", (1, 1))
    pal.putpalette(palette + [0] * (768 - len(palette)))
    img.quantize(palette=pal, dither=Image.Dither.NONE).save(args.out, optimize=True)
    print(args.out)


if __name__ == "__main__":
    main()
