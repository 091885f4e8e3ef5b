"""The minimal case behind videos that changed with machine load: Mitsuba's vertex normals on a bumpy grid,
recomputed --repeats times on 1 drjit thread and on --threads threads, against render.normals' fixed-order sums.

    python benchmarks/normals_determinism.py [--grid 300] [--repeats 20] [--threads 2]

Prints how many distinct results (by their bytes) each gives. Mitsuba's recompute_vertex_normals (run by
every update of a mesh's positions without its normals) adds each face's share into its vertices with atomic
adds across drjit's threads: on one thread one result, on several a different last bit from run to run, which
H.264 then spreads over later frames. render.normals sums each vertex's corners in one fixed order: one result.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.stack([x, y, 0.1 * np.sin(7 * x) * np.cos(5 * y)], -1).reshape(-1, 3).astype(np.float32)
    i = np.arange(n * n).reshape(n, n)
    faces = np.concatenate([np.stack([i[:-1, :-1], i[1:, :-1], i[:-1, 1:]], -1).reshape(-1, 3),
                            np.stack([i[1:, :-1], i[1:, 1:], i[:-1, 1:]], -1).reshape(-1, 3)])
    return v, faces


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grid", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()

    from synthsurg.render.mitsuba_env import import_mitsuba
    from synthsurg.render.normals import VertexNormals

    mi = import_mitsuba("llvm_ad_rgb")
    import drjit as dr

    v, faces = grid(args.grid)
    mesh = mi.Mesh("grid", len(v), len(faces), has_vertex_normals=True)
    p = mi.traverse(mesh)
    p["vertex_positions"] = mi.Float(v.ravel())
    p["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
    p.update()
    ours_normals = VertexNormals(mi, faces, len(v))
    print(f"{len(faces)} faces, {args.repeats} repeats each")
    for threads in (1, args.threads):
        dr.set_thread_count(threads)
        seen, ours = set(), set()
        for _ in range(args.repeats):
            mesh.recompute_vertex_normals()
            seen.add(hashlib.sha256(np.array(mi.traverse(mesh)["vertex_normals"]).tobytes()).hexdigest())
            ours.add(hashlib.sha256(np.array(ours_normals(mi.Float(v.ravel()))).tobytes()).hexdigest())
        print(f"{threads} drjit thread(s): Mitsuba's normals {len(seen)} distinct result(s), render.normals' {len(ours)}")


if __name__ == "__main__":
    main()
