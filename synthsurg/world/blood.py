"""Bleeding: pools of blood that well up on the tissue near the target, spread downhill, and are
suctioned away, and streams that run down the organs' flanks from a source.

A pool lives on the tissue's rest surface (x, y mm), so it deforms with the tissue; the renderer shows
its coverage, a map over the patch, as a glossy red film, and the ground truth marks a keypoint
under a thick enough pool as difficult (its texture is hidden). Pure functions of time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import BloodSpec

EDGE_MM = 0.4  # width of a pool's soft edge
SUCTION_S = 1.0  # a suctioned pool shrinks away over this long
WOBBLE = 0.25  # irregularity of a pool's outline, as a share of its radius
STREAM_GROW_S = 0.3  # a stream widens to its full width this long after its front has passed


@dataclass(frozen=True)
class Bleed:
    x_mm: float  # the source, on the rest surface
    y_mm: float
    start_s: float
    rate_mm2_s: float  # pool area growth
    max_radius_mm: float  # across the flow (the pool is `stretch` times longer downhill)
    stretch: float
    downhill: tuple[float, float]  # unit vector
    end_s: float  # suction starts

    def radius_mm(self, t_s: float) -> float:
        if t_s < self.start_s:
            return 0.0
        r = min(self.max_radius_mm, float(np.sqrt(self.rate_mm2_s * (t_s - self.start_s) / (np.pi * self.stretch))))
        return r * float(np.clip((self.end_s + SUCTION_S - t_s) / SUCTION_S, 0, 1))


def sample_bleeds(spec: BloodSpec, duration_s: float, target_mm: np.ndarray, surface_z, rng: np.random.Generator
                  ) -> tuple[Bleed, ...]:
    """Sources starting at random times, within spec.offset_mm of the target; surface_z(x, y) (of arrays)
    gives the rest height, whose slope sets which way a pool runs."""
    def source() -> tuple[float, float]:
        r, a = uniform(rng, spec.offset_mm), rng.uniform(0, 2 * np.pi)
        return float(target_mm[0] + r * np.cos(a)), float(target_mm[1] + r * np.sin(a))

    out = []
    for _ in range(int(rng.poisson(np.mean(spec.bleeds_per_min) * duration_s / 60))):
        x, y = source()
        slope = rest_slope(x, y, 1.0, surface_z)
        down = -slope / np.linalg.norm(slope) if np.linalg.norm(slope) > 0.5e-9 else np.array([1.0, 0.0])
        start, rate, radius, stretch = (rng.uniform(0, duration_s), uniform(rng, spec.rate_mm2_s),
                                        uniform(rng, spec.max_radius_mm), uniform(rng, spec.stretch))
        grown_s = np.pi * stretch * radius ** 2 / rate
        out.append(Bleed(x, y, float(start), rate, radius, stretch, (float(down[0]), float(down[1])),
                         float(start + grown_s + uniform(rng, spec.hold_s))))
    if spec.streams_per_min[1] > 0:  # drawn after the pools, so videos without streams are what they were
        for _ in range(int(rng.poisson(np.mean(spec.streams_per_min) * duration_s / 60))):
            out += stream(source(), float(rng.uniform(0, duration_s)), uniform(rng, spec.stream_width_mm),
                          uniform(rng, spec.stream_length_mm), uniform(rng, spec.stream_speed_mm_s),
                          uniform(rng, spec.hold_s), surface_z)
    return tuple(out)


def rest_slope(x: float, y: float, d_mm: float, surface_z) -> np.ndarray:
    """(dz/dx, dz/dy) of the rest surface at (x, y), by central differences over +/- d_mm."""
    z = surface_z(np.array([x + d_mm, x - d_mm, x, x]), np.array([y, y, y + d_mm, y - d_mm]))
    return np.array([z[0] - z[1], z[2] - z[3]]) / (2 * d_mm)


def downhill_course(source: tuple[float, float], length_mm: float, step_mm: float, surface_z) -> np.ndarray:
    """(K, 2) rest-surface points from the source, step_mm apart, each a step down the steepest slope of
    surface_z(x, y) from the last; it stops after length_mm, where the surface is level, or where the next
    step would not go down (the bottom of a hollow: blood pools there rather than rock across it)."""
    pts = [np.asarray(source, np.float64)]
    d = 0.5 * step_mm
    z_here = surface_z(pts[0][:1], pts[0][1:])[0]
    for _ in range(int(length_mm / step_mm + 1e-9)):
        x, y = pts[-1]
        slope = rest_slope(x, y, d, surface_z)
        norm = float(np.hypot(*slope))
        if norm < 1e-3:
            break
        nxt = pts[-1] - step_mm * slope / norm
        z_next = surface_z(nxt[:1], nxt[1:])[0]
        if z_next >= z_here:
            break
        pts.append(nxt)
        z_here = z_next
    return np.array(pts)


def stream(source: tuple[float, float], start_s: float, width_mm: float, length_mm: float, speed_mm_s: float,
           hold_s: float, surface_z) -> list[Bleed]:
    """A stream as a chain of small round pools along its downhill course, a third of its width apart:
    each wells up when the front (speed_mm_s from start_s) reaches it, over STREAM_GROW_S, to half the
    width; the whole stream is suctioned hold_s after its last pool has grown."""
    step = width_mm / 3
    course = downhill_course(source, length_mm, step, surface_z)
    arrive = start_s + step * np.arange(len(course)) / speed_mm_s
    r = width_mm / 2
    end = float(arrive[-1] + STREAM_GROW_S + hold_s)
    # round pools (stretch 1): their downhill direction plays no part
    return [Bleed(float(p[0]), float(p[1]), float(t), np.pi * r ** 2 / STREAM_GROW_S, r, 1.0, (1.0, 0.0), end)
            for p, t in zip(course, arrive)]


def coverage(x_mm: np.ndarray, y_mm: np.ndarray, t_s: float, bleeds: tuple[Bleed, ...],
             wobble: np.ndarray | float = 0.0) -> np.ndarray:
    """Blood coverage in [0, 1] at rest-surface points; wobble in [-1, 1] (same shape) roughens the outlines.

    A pool is the circle of radius r around its source, stretched downhill to half-axes stretch * r along
    the flow and r across it (its uphill end stays r behind the source), with an EDGE_MM soft edge."""
    x, y = np.broadcast_arrays(np.asarray(x_mm, np.float64), np.asarray(y_mm, np.float64))
    out = np.zeros(x.shape, np.float32)
    for b in bleeds:
        r = b.radius_mm(t_s)
        if r <= 0:
            continue
        dx, dy = b.downhill
        cx, cy = b.x_mm + (b.stretch - 1) * r * dx, b.y_mm + (b.stretch - 1) * r * dy
        along = ((x - cx) * dx + (y - cy) * dy) / b.stretch
        across = -(x - cx) * dy + (y - cy) * dx
        d = np.hypot(along, across)
        np.maximum(out, np.clip((r * (1 + WOBBLE * wobble) - d) / EDGE_MM + 0.5, 0, 1), out=out)
    return out


@dataclass(frozen=True, eq=False)
class BloodMap:
    """Coverage sampled over the tissue patch: texel (i, j) is centred at x = -size/2 + (j + 0.5) texel,
    y = -size/2 + (i + 0.5) texel (rest surface)."""

    bleeds: tuple[Bleed, ...]
    size_mm: float
    texels: int
    wobble: np.ndarray  # (texels, texels) in [-1, 1]

    @property
    def texel_mm(self) -> float:
        return self.size_mm / self.texels

    def centres_mm(self) -> np.ndarray:
        return -self.size_mm / 2 + (np.arange(self.texels) + 0.5) * self.texel_mm

    def image(self, t_s: float) -> np.ndarray:
        """(texels, texels) float32 coverage at time t_s."""
        c = self.centres_mm()
        out = np.zeros((self.texels, self.texels), np.float32)
        for b in self.bleeds:  # each pool over its own bounding box only
            reach = b.radius_mm(t_s) * (1 + WOBBLE) * (2 * b.stretch - 1) + EDGE_MM
            if reach <= EDGE_MM:
                continue
            lo = np.searchsorted(c, [b.x_mm - reach, b.y_mm - reach])
            hi = np.searchsorted(c, [b.x_mm + reach, b.y_mm + reach])
            x, y = np.meshgrid(c[lo[0]:hi[0]], c[lo[1]:hi[1]])
            box = out[lo[1]:hi[1], lo[0]:hi[0]]
            np.maximum(box, coverage(x, y, t_s, (b,), self.wobble[lo[1]:hi[1], lo[0]:hi[0]]), out=box)
        return out

    def at(self, x_mm: np.ndarray, y_mm: np.ndarray, t_s: float) -> np.ndarray:
        """Coverage at rest-surface points, with the outline roughness of their nearest texel."""
        j = np.clip(((np.asarray(x_mm) + self.size_mm / 2) / self.texel_mm).astype(int), 0, self.texels - 1)
        i = np.clip(((np.asarray(y_mm) + self.size_mm / 2) / self.texel_mm).astype(int), 0, self.texels - 1)
        return coverage(x_mm, y_mm, t_s, self.bleeds, self.wobble[i, j])
