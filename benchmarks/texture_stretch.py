"""How much each organ kind's texture is stretched on its surface: its own chart's uv (world.charts) against
the bed's planar map from above, side by side on the same rest meshes.

    python benchmarks/texture_stretch.py [--preset handheld-abdomen] [--videos 4] [--seed 0]

Per face, the two singular values of the map from the texture (mm at the texture's scale) onto the rest
surface; the stretch is the larger over the smaller (1: a square stays a square) and the scale their mean (1:
the texture's size). Printed per kind, weighted by face area: the share of the surface stretched more than
1.5 and more than 3 times, and the mean scale.
"""

from __future__ import annotations

import argparse

import numpy as np

from synthsurg.spec import load_preset
from synthsurg.world.timeline import build_world


def singular_values(vertices_mm: np.ndarray, uv_mm: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per face: (2,) singular values of d(surface)/d(uv), and the face's area."""
    p, q = vertices_mm[faces], uv_mm[faces]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], -1)  # (M, 3, 2)
    d = np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]], -1)  # (M, 2, 2)
    ok = np.abs(np.linalg.det(d)) > 1e-12
    jac = e[ok] @ np.linalg.inv(d[ok])
    area = 0.5 * np.linalg.norm(np.cross(e[ok][..., 0], e[ok][..., 1]), axis=1)
    return np.linalg.svd(jac, compute_uv=False), area


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="handheld-abdomen")
    ap.add_argument("--videos", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    spec = load_preset(args.preset)
    rows: dict[tuple[str, str], list] = {}
    for video in range(args.videos):
        tissue = build_world(spec, args.seed, video).tissue
        planar = (np.column_stack([tissue.vertices_mm[:, :2], np.ones(len(tissue.vertices_mm))])
                  @ tissue.uv_from_xy.T) / tissue.texture_per_mm
        for part in tissue.parts:
            faces = tissue.faces[part.faces]
            for name, uv in (("planar", planar), ("own", tissue.uv / tissue.texture_per_mm)):
                rows.setdefault((part.kind, name), []).append(singular_values(tissue.vertices_mm, uv, faces))
    print(f"{args.preset}, {args.videos} videos: share of the surface stretched > 1.5x / > 3x, mean scale")
    for (kind, name), got in rows.items():
        sv, area = np.concatenate([g[0] for g in got]), np.concatenate([g[1] for g in got])
        stretch = sv[:, 0] / np.maximum(sv[:, 1], 1e-12)
        w = area / area.sum()
        print(f"  {kind:7s} {name:6s}: {100 * w[stretch > 1.5].sum():5.1f} % / {100 * w[stretch > 3].sum():5.1f} %, "
              f"scale {np.sum(w * sv.mean(axis=1)):.2f}")


if __name__ == "__main__":
    main()
