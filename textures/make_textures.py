"""Writes the committed texture library: textures/NAME_{albedo,roughness,bump}.png, 512 px, tiling.

    python textures/make_textures.py [--size 512] [--out textures]

Each NAME is a palette of synthsurg.world.texture, drawn from a fixed seed, so a rerun gives the
same files (the test suite checks that the committed ones are what this script makes).
"""

from __future__ import annotations

import argparse
import zlib
from pathlib import Path

import numpy as np

from synthsurg.world.texture import PALETTES, TEXTURES_DIR, save_maps, tissue_maps

SIZE_PX = 512


def library_maps(name: str, size: int = SIZE_PX):
    return tissue_maps(np.random.default_rng(zlib.crc32(name.encode())), size, PALETTES[name])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=SIZE_PX)
    ap.add_argument("--out", type=Path, default=TEXTURES_DIR)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name in PALETTES:
        save_maps(library_maps(name, args.size), args.out, name)
        print(f"wrote {args.out}/{name}_{{albedo,roughness,bump}}.png")


if __name__ == "__main__":
    main()
