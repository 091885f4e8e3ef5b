"""Scene composition: organs lying on the tissue bed, each its own mesh (and, in the renderer, material).

The bed (world.tissue.make_tissue: the abdominal wall and peritoneum, or the heart's surface) is part 0.
Over it lie, in this order: solid organs (half-ellipsoids on an elliptic footprint, smooth and glossy),
bowel loops (bent tubes whose radius narrows at haustra-like folds, rounded ends), fat clusters (squashed
ellipsoidal lobules) and fascia sheets (thin sheets draped over whatever lies below them). Each sinks a
little into what it lies on, so no crack shows; its edge over the deeper bed is a real depth edge.
A fascia sheet may be translucent: a per-vertex opacity, highest in its middle and fraying out to 0 at
its rim, blends its look with that of the part it mostly lies on (the renderer's blend; the sheet stays
the surface the truth tracks).

All parts are concatenated into one TissueMesh (faces indexed over all vertices), so the ground truth
treats every part alike: a keypoint is a material point of any part. `envelope_mm` is the rest height
of the topmost surface on the bed's grid (what the camera aims at; moved to a frame's time, what a tool
rides over: World.surface_z), and `top_part` which part that is. Texture coordinates of a part are the
bed's planar map of the rest (x, y), or for a solid organ or a bowel loop its own chart (world.charts: over
and down the dome; along and around the loop; a fascia sheet on a solid organ takes the organ's), over
which the renderer lays the blood map through the rest points of the chart's texels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import OrgansSpec
from synthsurg.world.charts import dome_chart_mm, tube_chart_mm

SINK_MM = 1.0  # a solid organ's rim lies this far below the bed (no crack between them)
FASCIA_LIFT_MM = 0.8  # a fascia sheet's height over what lies below it
RING_SECTORS = 96  # around a polar patch
FASCIA_RINGS = 24  # rings of a fascia sheet's polar patch (its mesh and its opacity agree on them)
TUBE_SECTORS = 28  # around a bowel loop
# each kind's library texture (the solid organs' is organs.solid_texture)
KIND_TEXTURE = {"bowel": "bowel", "fat": "fat", "fascia": "fascia"}


@dataclass(frozen=True)
class Part:
    """One organ of the composed tissue: its kind (bed, solid, bowel, fat, fascia), library texture (None:
    the bed's own maps), vertex and face ranges in the concatenated mesh, and its own breathing slide."""

    kind: str
    texture: str | None
    first_vertex: int
    n_vertices: int
    first_face: int
    n_faces: int
    slide_mm: tuple[float, float] = (0.0, 0.0)
    under: int = 0  # the part it mostly lies on (whose look shows through a translucent sheet)

    @property
    def vertices(self) -> slice:
        return slice(self.first_vertex, self.first_vertex + self.n_vertices)

    @property
    def faces(self) -> slice:
        return slice(self.first_face, self.first_face + self.n_faces)


def grid_height_mm(z: np.ndarray, size_mm: float, x, y) -> np.ndarray:
    """Bilinear value of a height grid (n x n over the patch, x along columns) at (x, y), clamped to the patch."""
    n = z.shape[0]
    fx = np.clip((np.asarray(x, np.float64) + size_mm / 2) / size_mm * (n - 1), 0, n - 1.000001)
    fy = np.clip((np.asarray(y, np.float64) + size_mm / 2) / size_mm * (n - 1), 0, n - 1.000001)
    j, i = fx.astype(np.int64), fy.astype(np.int64)
    a, b = fx - j, fy - i
    return (1 - a) * (1 - b) * z[i, j] + a * (1 - b) * z[i, j + 1] + (1 - a) * b * z[i + 1, j] + a * b * z[i + 1, j + 1]


def grid_nearest(values: np.ndarray, size_mm: float, x, y) -> np.ndarray:
    """A grid's value (n x n over the patch, x along columns) at the grid point nearest (x, y), clamped to it."""
    n = values.shape[0]
    j, i = (np.clip(np.rint((np.asarray(c, np.float64) + size_mm / 2) / size_mm * (n - 1)), 0, n - 1).astype(np.int64)
            for c in (x, y))
    return values[i, j]


def polar_patch(rings: int, sectors: int = RING_SECTORS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit disk as a centre vertex and `rings` rings (denser towards the rim): per vertex its radius
    r in [0, 1] and angle; faces wound counter-clockwise seen from +z."""
    r = np.sin(0.5 * np.pi * np.arange(1, rings + 1) / rings)
    ang = 2 * np.pi * np.arange(sectors) / sectors
    radius = np.concatenate([[0.0], np.repeat(r, sectors)])
    angle = np.concatenate([[0.0], np.tile(ang, rings)])
    j = np.arange(sectors)
    fan = np.stack([np.zeros(sectors, np.int64), 1 + j, 1 + (j + 1) % sectors], 1)
    i = np.arange(rings - 1)[:, None]
    a = 1 + i * sectors + j
    b = 1 + i * sectors + (j + 1) % sectors
    c, d = a + sectors, b + sectors
    quads = np.concatenate([np.stack([a, c, d], -1).reshape(-1, 3), np.stack([a, d, b], -1).reshape(-1, 3)])
    return radius, angle, np.concatenate([fan, quads]).astype(np.int64)


def _ellipse_xy(centre, half_axes, angle_rad, radius, angle):
    ca, sa = np.cos(angle_rad), np.sin(angle_rad)
    lx, ly = half_axes[0] * radius * np.cos(angle), half_axes[1] * radius * np.sin(angle)
    return centre[0] + ca * lx - sa * ly, centre[1] + sa * lx + ca * ly


def _ellipse_r2(x, y, centre, half_axes, angle_rad):
    dx, dy = x - centre[0], y - centre[1]
    ca, sa = np.cos(angle_rad), np.sin(angle_rad)
    return ((ca * dx + sa * dy) / half_axes[0]) ** 2 + ((-sa * dx + ca * dy) / half_axes[1]) ** 2


@dataclass(frozen=True)
class Solid:
    centre_mm: tuple[float, float]
    half_axes_mm: tuple[float, float]
    angle_rad: float
    height_mm: float
    tilt: tuple[float, float]  # the dome leans: height scales by 1 + tilt . (local x, y) / half axes

    def top(self, x, y, below):
        """Height at (x, y) (NaN outside the footprint); its rim lies SINK_MM under `below`."""
        r2 = _ellipse_r2(x, y, self.centre_mm, self.half_axes_mm, self.angle_rad)
        dx, dy = np.asarray(x) - self.centre_mm[0], np.asarray(y) - self.centre_mm[1]
        lean = 1 + (self.tilt[0] * dx + self.tilt[1] * dy) / max(self.half_axes_mm)
        h = (self.height_mm + SINK_MM) * lean * np.sqrt(np.clip(1 - r2, 0, 1)) - SINK_MM
        return np.where(r2 <= 1, below(x, y) + h, np.nan)

    def mesh(self, below):
        radius, angle, faces = polar_patch(36)
        x, y = _ellipse_xy(self.centre_mm, self.half_axes_mm, self.angle_rad, radius * (1 - 1e-9), angle)
        return np.stack([x, y, self.top(x, y, below)], 1), faces

    def chart(self, vertices_mm: np.ndarray, below) -> np.ndarray:
        """(n_vertices, 2) the organ's own texture chart coordinates: azimuthal equidistant about its footprint's
        centre (charts.dome_chart_mm: no stretch down its steep rim)."""
        (a, b), turn = self.half_axes_mm, self.angle_rad

        def footprint(angle):
            return 1 / np.hypot(np.cos(angle - turn) / a, np.sin(angle - turn) / b)

        return dome_chart_mm(vertices_mm[:, :2], self.centre_mm, footprint, lambda x, y: self.top(x, y, below))


@dataclass(frozen=True)
class Bowel:
    """A tube along a bent centre line, lying on what is below it (smoothed along the line, so it drapes
    over an edge rather than kinking); its radius narrows by a tenth at folds every period_mm."""

    centre_xy_mm: np.ndarray  # (n, 2) centre line, evenly spaced, 1 mm apart or less
    radius_mm: float
    period_mm: float

    def radii(self) -> np.ndarray:
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.centre_xy_mm, axis=0), axis=1))])
        length = s[-1]
        fold = (0.5 + 0.5 * np.cos(2 * np.pi * s / self.period_mm)) ** 6
        end = np.clip(np.minimum(s, length - s) / self.radius_mm, 0, 1)  # rounded ends: a quarter circle
        return self.radius_mm * (1 - fold / 10) * np.sqrt(1 - (1 - end) ** 2)

    def centre_z(self, below) -> np.ndarray:
        c = self.centre_xy_mm
        z = below(c[:, 0], c[:, 1])
        step = float(np.linalg.norm(c[1] - c[0]))
        half = max(int(self.radius_mm / step), 1)  # a running maximum, then mean, over about a radius either side
        padded = np.pad(z, half, mode="edge")
        z = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(axis=1)
        z = np.convolve(np.pad(z, half, mode="edge"), np.ones(2 * half + 1) / (2 * half + 1), mode="valid")
        return z + 0.6 * self.radius_mm  # sunk by 40 % into what is below

    def top(self, x, y, below):
        """Height of the tube's top at (x, y) (NaN where it does not cover)."""
        c, rho, cz = self.centre_xy_mm, self.radii(), self.centre_z(below)
        d2 = (x[:, None] - c[None, :, 0]) ** 2 + (y[:, None] - c[None, :, 1]) ** 2
        h = cz[None, :] + np.sqrt(np.maximum(rho[None, :] ** 2 - d2, 0))
        h[d2 >= rho[None, :] ** 2] = -np.inf
        out = h.max(axis=1) if h.shape[1] else np.full(len(x), -np.inf)
        return np.where(np.isfinite(out), out, np.nan)

    def mesh(self, below):
        c, rho, cz = self.centre_xy_mm, self.radii(), self.centre_z(below)
        keep = rho > 0.25 * self.radius_mm  # ends closed by a fan to the last centre point
        c, rho, cz = c[keep], rho[keep], cz[keep]
        t = np.gradient(c, axis=0)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        normal = np.stack([-t[:, 1], t[:, 0], np.zeros(len(t))], 1)
        phi = 2 * np.pi * np.arange(TUBE_SECTORS) / TUBE_SECTORS
        centre = np.column_stack([c, cz])
        ring = (centre[:, None, :] + rho[:, None, None] * (np.cos(phi)[None, :, None] * normal[:, None, :]
                                                          + np.sin(phi)[None, :, None] * np.array([0, 0, 1.0])))
        n, k = len(c), TUBE_SECTORS
        v = np.concatenate([ring.reshape(-1, 3), centre[[0, -1]]])
        j = np.arange(k)
        i = np.arange(n - 1)[:, None]
        a, b = i * k + j, i * k + (j + 1) % k
        faces = [np.stack([a, b + k, a + k], -1).reshape(-1, 3), np.stack([a, b, b + k], -1).reshape(-1, 3),
                 np.stack([np.full(k, n * k), (j + 1) % k, j], 1), np.stack([np.full(k, n * k + 1), (n - 1) * k + j,
                                                                           (n - 1) * k + (j + 1) % k], 1)]
        return v, outward(v, np.concatenate(faces).astype(np.int64))

    def chart(self, vertices_mm: np.ndarray, below) -> np.ndarray:
        """(n_vertices, 2) the loop's own texture chart coordinates (charts.tube_chart_mm); its end caps'
        centres at their rings' along and halfway round. (below: unused; Solid.chart's needs it.)"""
        k = TUBE_SECTORS
        rings = vertices_mm[:-2].reshape(-1, k, 3)
        chart = tube_chart_mm(rings, self.radius_mm).reshape(len(rings), k, 2)
        caps = np.column_stack([chart[[0, -1], 0, 0], np.full(2, np.pi * self.radius_mm)])
        return np.concatenate([chart.reshape(-1, 2), caps])


@dataclass(frozen=True)
class Fat:
    """A cluster of squashed ellipsoidal lobules, each sunk by 30 % of its height into what lies below."""

    centres_xy_mm: np.ndarray  # (n, 2)
    radii_mm: np.ndarray  # (n,)

    SQUASH = 0.55  # height over horizontal radius

    def centres_z(self, below) -> np.ndarray:
        return below(self.centres_xy_mm[:, 0], self.centres_xy_mm[:, 1]) + 0.3 * self.SQUASH * self.radii_mm

    def top(self, x, y, below):
        """Height of the highest lobule at (x, y) (NaN where none covers)."""
        c, r, cz = self.centres_xy_mm, self.radii_mm, self.centres_z(below)
        d2 = ((x[:, None] - c[None, :, 0]) ** 2 + (y[:, None] - c[None, :, 1]) ** 2) / r[None, :] ** 2
        h = cz[None, :] + self.SQUASH * r[None, :] * np.sqrt(np.maximum(1 - d2, 0))
        h[d2 >= 1] = -np.inf
        out = h.max(axis=1)
        return np.where(np.isfinite(out), out, np.nan)

    def mesh(self, below):
        import trimesh

        unit = trimesh.creation.icosphere(subdivisions=2)
        uv, uf = np.asarray(unit.vertices, np.float64), np.asarray(unit.faces, np.int64)
        cz = self.centres_z(below)
        verts = [uv * np.array([r, r, self.SQUASH * r]) + np.array([c[0], c[1], z])
                 for c, r, z in zip(self.centres_xy_mm, self.radii_mm, cz)]
        return np.concatenate(verts), np.concatenate([uf + k * len(uv) for k in range(len(verts))])


@dataclass(frozen=True)
class Fascia:
    """A sheet on an elliptic footprint, FASCIA_LIFT_MM over what lies below; `opacity` in its middle
    (1: opaque), fraying out to 0 over the outer `fray` of its radius (per RING_SECTORS angle)."""

    centre_mm: tuple[float, float]
    half_axes_mm: tuple[float, float]
    angle_rad: float
    opacity: float = 1.0
    fray: np.ndarray | None = None  # (RING_SECTORS,) in (0, 1]; None: opaque to the rim

    def top(self, x, y, below):
        """The sheet's height at (x, y) (NaN outside it)."""
        inside = _ellipse_r2(x, y, self.centre_mm, self.half_axes_mm, self.angle_rad) <= 1
        return np.where(inside, below(x, y) + FASCIA_LIFT_MM, np.nan)

    def mesh(self, below):
        radius, angle, faces = polar_patch(FASCIA_RINGS)
        x, y = _ellipse_xy(self.centre_mm, self.half_axes_mm, self.angle_rad, radius, angle)
        return np.stack([x, y, below(x, y) + FASCIA_LIFT_MM], 1), faces

    def vertex_opacity(self) -> np.ndarray:
        """Per mesh vertex: `opacity`, falling smoothly to 0 at the rim over the outer `fray` of the radius."""
        radius, _, _ = polar_patch(FASCIA_RINGS)
        if self.fray is None:
            return np.full(len(radius), self.opacity)
        t = np.clip((1 - radius) / np.concatenate([[1.0], np.tile(self.fray, FASCIA_RINGS)]), 0, 1)
        return self.opacity * t * t * (3 - 2 * t)


def fray_profile(rng: np.random.Generator, lo: float = 0.15, hi: float = 0.45) -> np.ndarray:
    """A ragged rim: per angle, the outer fraction of the radius over which a sheet fades out (a few
    random harmonics, so neighbouring angles fade alike)."""
    angle = 2 * np.pi * np.arange(RING_SECTORS) / RING_SECTORS
    k = np.arange(1, 6)[:, None]
    amplitude, phase = rng.normal(0, 1, (5, 1)) / k, rng.uniform(0, 2 * np.pi, (5, 1))
    wave = (amplitude * np.cos(k * angle + phase)).sum(0)
    wave = (wave - wave.min()) / max(np.ptp(wave), 1e-9)
    return lo + (hi - lo) * wave


def outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces of a closed surface wound so that its normals point out (positive signed volume)."""
    p = vertices[faces]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum()
    return faces if volume > 0 else faces[:, ::-1].copy()


def _sinuous_line(start, angle_rad: float, length_mm: float, rng: np.random.Generator) -> np.ndarray:
    """A smoothly bending centre line, about 1 mm between points."""
    n = max(int(length_mm / 1.0), 8)
    s = np.linspace(0, length_mm, n)
    k0, k1 = rng.uniform(-0.015, 0.015), rng.uniform(0.01, 0.04)
    wave = rng.uniform(30, 70)
    heading = angle_rad + k0 * s + k1 * wave / (2 * np.pi) * np.sin(2 * np.pi * s / wave + rng.uniform(0, 2 * np.pi))
    step = np.stack([np.cos(heading), np.sin(heading)], 1) * (length_mm / (n - 1))
    line = np.concatenate([[np.zeros(2)], np.cumsum(step[:-1], axis=0)])
    return line - line[n // 2] + np.asarray(start)


def sample_organs(spec: OrgansSpec, rng: np.random.Generator) -> list[tuple[str, object]]:
    """The organs of one video, in stacking order, as (kind, shape)."""
    spread = spec.spread_mm

    def place():
        return rng.uniform(-1, 1, 2) * spread

    out: list[tuple[str, object]] = []
    for _ in range(spec.solid):
        a, b = sorted((uniform(rng, spec.solid_radius_mm), uniform(rng, spec.solid_radius_mm)), reverse=True)
        out.append(("solid", Solid(tuple(place()), (a, b), rng.uniform(0, np.pi), uniform(rng, spec.solid_height_mm),
                                   tuple(rng.uniform(-0.25, 0.25, 2)))))
    for _ in range(spec.bowel):
        line = _sinuous_line(place(), rng.uniform(0, 2 * np.pi), uniform(rng, spec.bowel_length_mm), rng)
        out.append(("bowel", Bowel(line, uniform(rng, spec.bowel_radius_mm), uniform(rng, spec.haustra_period_mm))))
    for _ in range(spec.fat):
        c = place()
        n = spec.fat_lobules
        out.append(("fat", Fat(c + rng.normal(0, 4.0, (n, 2)), rng.uniform(*spec.fat_radius_mm, n))))
    for _ in range(spec.fascia):
        a = uniform(rng, spec.fascia_radius_mm)
        centre, axes, angle = tuple(place()), (a, a * rng.uniform(0.4, 0.9)), rng.uniform(0, np.pi)
        opacity = uniform(rng, spec.fascia_opacity)  # opaque sheets draw nothing more: their scenes are as before
        out.append(("fascia", Fascia(centre, axes, angle, opacity, None if opacity == 1 else fray_profile(rng))))
    return out


def compose(bed_vertices_mm: np.ndarray, bed_faces: np.ndarray, grid: int, size_mm: float, spec: OrgansSpec,
            solid_texture: str, rng: np.random.Generator):
    """Bed plus organs: (vertices, faces, parts, envelope_mm, top_part, opacity, charts), the organs drawn from
    rng. Each organ lies on the envelope of what came before it (the bed alone for solid organs). top_part:
    which part is topmost at each grid point. opacity: per vertex, None when every part is opaque. charts: per
    part, its vertices' coordinates in a texture chart and whose chart that is: a solid organ's or a bowel
    loop's own, and a fascia sheet's that of the solid organ it lies on (so a translucent sheet shows that
    organ's look as the organ beside it does; a loop's chart does not reach over the bed beside it, so a
    sheet on a loop keeps the planar map); None: the bed's planar map."""
    xs = np.linspace(-size_mm / 2, size_mm / 2, grid)
    gx, gy = np.meshgrid(xs, xs)
    bed_z = bed_vertices_mm[:, 2].reshape(grid, grid)
    envelope = bed_z.copy()
    top_part = np.zeros(envelope.shape, np.int64)  # which part is topmost at each grid point
    verts, faces = [bed_vertices_mm], [bed_faces]
    opacity = [np.ones(len(bed_vertices_mm))]
    charts: list[tuple[np.ndarray, int] | None] = [None]
    solids: dict[int, Solid] = {}
    parts = [Part("bed", None, 0, len(bed_vertices_mm), 0, len(bed_faces))]
    n_v, n_f = len(bed_vertices_mm), len(bed_faces)

    def bed(x, y):
        return grid_height_mm(bed_z, size_mm, x, y)

    for kind, shape in sample_organs(spec, rng):
        below_grid = envelope.copy()

        def below(x, y, g=below_grid):
            return grid_height_mm(g, size_mm, x, y)

        support = bed if kind == "solid" else below
        v, f = shape.mesh(support)
        lo, hi = v[:, :2].min(axis=0) - 1, v[:, :2].max(axis=0) + 1
        near = (gx >= lo[0]) & (gx <= hi[0]) & (gy >= lo[1]) & (gy <= hi[1])  # the grid under its footprint
        top = shape.top(gx[near], gy[near], support)
        covered = top_part[near][np.isfinite(top)]
        under = int(np.bincount(covered).argmax()) if len(covered) else 0
        top_part[near] = np.where(top > envelope[near], len(parts), top_part[near])
        envelope[near] = np.fmax(envelope[near], top)
        slide = uniform(rng, spec.slide_mm)
        a = rng.uniform(0, 2 * np.pi)
        texture = solid_texture if kind == "solid" else KIND_TEXTURE[kind]
        parts.append(Part(kind, texture, n_v, len(v), n_f, len(f), (float(slide * np.cos(a)), float(slide * np.sin(a))),
                          under))
        opacity.append(shape.vertex_opacity() if kind == "fascia" else np.ones(len(v)))
        owner = None if charts[under] is None else charts[under][1]  # the chart of what it lies on
        if kind in ("solid", "bowel"):  # its own chart
            charts.append((shape.chart(v, support), len(parts) - 1))
        elif kind == "fascia" and owner is not None and parts[owner].kind == "solid":  # draped over a solid organ
            charts.append((solids[owner].chart(v, bed), owner))  # its chart is a function of (x, y): also here
        else:
            charts.append(None)
        if kind == "solid":
            solids[len(parts) - 1] = shape
        verts.append(v)
        faces.append(f + n_v)
        n_v, n_f = n_v + len(v), n_f + len(f)
    opacity = np.concatenate(opacity)
    return (np.concatenate(verts), np.concatenate(faces), tuple(parts), envelope, top_part,
            None if opacity.min() == 1 else opacity, tuple(charts))
