"""Writes the committed texture library: textures/NAME_{albedo,roughness,bump,vessels}.png, tiling;
1024 px for the beds and the large organs (sharp capillaries at 1280x1024), 512 px for fat and fascia.

    python -m synthsurg.world.make_textures [--out textures]

Each NAME is a palette of synthsurg.world.texture, drawn from a fixed seed, so a rerun gives the
same files (the test suite checks that the committed ones are what this script makes).
"""

from __future__ import annotations

import argparse
import zlib
from pathlib import Path

import numpy as np

from synthsurg.world.texture import PALETTES, TEXTURES_DIR, save_maps, tissue_maps

SIZE_PX = {"abdomen": 1024, "kidney": 1024, "heart": 1024, "liver": 1024, "bowel": 1024, "fat": 512, "fascia": 512, "peritoneum": 1024}


def library_maps(name: str):
    return tissue_maps(np.random.default_rng(zlib.crc32(name.encode())), SIZE_PX[name], PALETTES[name])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=TEXTURES_DIR)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name in PALETTES:
        save_maps(library_maps(name), args.out, name)
        print(f"wrote {args.out}/{name}_{{albedo,roughness,bump,vessels}}.png")


if __name__ == "__main__":
    main()
