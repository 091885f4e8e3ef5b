"""Procedural tissue bed: a heightfield patch (mm) with organ-like curvature, bulges, folds and lobes;
organs lie on it (world.organs, with_organs).

The rest surface z = h(x, y) lies under a camera looking down -z; the (tiling) texture repeats every
texture_mm, at a random offset and rotation, on the bed's planar map from above (a charted organ's own
chart keeps that scale: with_organs). Triangles are wound so that normals point up (+z), towards the
camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import OrgansSpec, TissueSpec
from synthsurg.world.charts import stack
from synthsurg.world.organs import Part, compose


@dataclass(frozen=True, eq=False)
class TissueMesh:
    """Every tissue part (the bed first, vertex (i, j) of its grid is index i * grid + j) in one mesh."""

    vertices_mm: np.ndarray  # (N, 3) float64, rest shape
    faces: np.ndarray  # (M, 3) int64
    uv: np.ndarray  # (N, 2) float64
    grid: int  # the bed's vertices per side
    uv_from_xy: np.ndarray  # (2, 3) affine: texture uv of a rest position (x, y, 1)
    parts: tuple[Part, ...]  # which vertices and faces are which organ
    envelope_mm: np.ndarray  # (grid, grid) rest height of the topmost surface over the bed's grid
    top_part: np.ndarray | None = None  # (grid, grid) index of the part topmost there; None: the bed everywhere
    opacity: np.ndarray | None = None  # (N,) per vertex, < 1 on translucent sheets; None: all opaque
    # per part, the part whose texture chart its uv is in (world.charts; atlas mm at the bed's texture scale: an
    # organ's own, or for a sheet the solid organ under it, through any sheets between), None: the bed's planar
    # map; the field None: every part's uv is the planar map
    charted: tuple[int | None, ...] | None = None

    @property
    def texture_per_mm(self) -> float:
        """The texture's scale: uv per mm of the planar map (which turns, but does not stretch), and of every chart."""
        return float(np.hypot(*self.uv_from_xy[:, 0]))

    def face_part(self) -> np.ndarray:
        """(M,) the part index of each face."""
        return np.repeat(np.arange(len(self.parts)), [p.n_faces for p in self.parts])


def grid_faces(n: int) -> np.ndarray:
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    # (x along j, y along i): a-b-d and a-d-c are counter-clockwise seen from +z
    return np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int64)


def height_mm(x: np.ndarray, y: np.ndarray, spec: TissueSpec, rng: np.random.Generator) -> np.ndarray:
    half = spec.size_mm / 2
    r2 = (x ** 2 + y ** 2) / half ** 2
    z = uniform(rng, spec.dome_mm) * (1 - r2)  # convex, organ-like
    for _ in range(spec.bumps):
        cx, cy = rng.uniform(-0.8, 0.8, 2) * half
        rad = uniform(rng, spec.bump_radius_mm)
        z += uniform(rng, spec.bump_height_mm) * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * rad ** 2))
    for _ in range(spec.folds):
        ang = rng.uniform(0, np.pi)
        period = uniform(rng, spec.fold_period_mm)
        s = x * np.cos(ang) + y * np.sin(ang)
        envelope = np.exp(-((x * np.sin(ang) - y * np.cos(ang)) ** 2) / (2 * (0.4 * half) ** 2))
        z += uniform(rng, spec.fold_amp_mm) * envelope * np.sin(2 * np.pi * s / period + rng.uniform(0, 2 * np.pi))
    lobes = np.zeros_like(z)
    for _ in range(spec.lobes):
        centre = rng.uniform(-0.6, 0.6, 2) * half
        lobes = np.maximum(lobes, lobe_mm(x, y, centre, rng.uniform(0, np.pi), uniform(rng, spec.lobe_bend_per_mm),
                                          uniform(rng, spec.lobe_length_mm), uniform(rng, spec.lobe_radius_mm),
                                          uniform(rng, spec.lobe_height_mm)))
    return z + lobes


def lobe_mm(x: np.ndarray, y: np.ndarray, centre_mm, angle_rad: float, bend_per_mm: float, length_mm: float,
            radius_mm: float, height_mm: float) -> np.ndarray:
    """Height of a lobe over the surface: a half-elliptic cross-section (steep at its edge: a depth edge
    and a crease) around a bent centre line through centre_mm along angle_rad, with rounded ends."""
    dx, dy = x - centre_mm[0], y - centre_mm[1]
    s = dx * np.cos(angle_rad) + dy * np.sin(angle_rad)  # along the line
    d = -dx * np.sin(angle_rad) + dy * np.cos(angle_rad) - 0.5 * bend_per_mm * s ** 2  # across it
    beyond = np.maximum(np.abs(s) - length_mm / 2, 0)
    e2 = (d ** 2 + beyond ** 2) / radius_mm ** 2
    return height_mm * np.sqrt(np.maximum(1 - e2, 0))


def make_tissue(spec: TissueSpec, rng: np.random.Generator) -> TissueMesh:
    n = spec.grid
    xs = np.linspace(-spec.size_mm / 2, spec.size_mm / 2, n)
    x, y = np.meshgrid(xs, xs)  # x along j, y along i
    z = height_mm(x, y, spec, rng)
    vertices = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    a = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    uv_from_xy = np.column_stack([rot / spec.texture_mm, rng.uniform(0, 1, 2)])
    uv = np.column_stack([x.ravel(), y.ravel(), np.ones(n * n)]) @ uv_from_xy.T
    faces = grid_faces(n)
    return TissueMesh(vertices, faces, uv, n, uv_from_xy, (Part("bed", None, 0, len(vertices), 0, len(faces)),), z)


def with_organs(bed: TissueMesh, spec: OrgansSpec, size_mm: float, solid_texture: str,
                rng: np.random.Generator) -> TissueMesh:
    """The bed with the organs of `spec` lying on it (the bed unchanged when there are none); texture
    coordinates of every part from the bed's planar map of the rest (x, y), but for a part with its own chart
    (a solid organ, a bowel loop, and a fascia sheet on a solid organ): its chart coordinates at the bed's
    texture scale,
    the charts stacked in an atlas (each its own rows, so two loops start at different places of the tiling
    texture too)."""
    vertices, faces, parts, envelope, top, opacity, charts = compose(bed.vertices_mm, bed.faces, bed.grid, size_mm,
                                                                     spec, solid_texture, rng)
    if len(parts) == 1:
        return bed
    uv = np.column_stack([vertices[:, :2], np.ones(len(vertices))]) @ bed.uv_from_xy.T
    groups: dict[int, list[int]] = {}  # the parts in each chart (its organ's own, and the sheets over it)
    for i, chart in enumerate(charts):
        if chart is not None:
            groups.setdefault(chart[1], []).append(i)
    offsets = stack([np.concatenate([charts[i][0] for i in members]) for members in groups.values()])
    for members, offset in zip(groups.values(), offsets):
        for i in members:
            uv[parts[i].vertices] = (charts[i][0] + offset) * bed.texture_per_mm
    return TissueMesh(vertices, faces, uv, bed.grid, bed.uv_from_xy, parts, envelope, top, opacity,
                      tuple(None if c is None else c[1] for c in charts))
