"""Instrument primitives (a black shaft with steel jaws; an ultrasound probe block) and their passes.

A pass enters the field from outside, sweeps over (or beside) the target at a few mm height
(optionally dipping to touch and push the tissue, optionally stopping there a while to work) and
leaves. Outside its pass a tool is parked far below the tissue, where no camera sees it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import ToolsSpec

PARK_MM = np.array([0.0, 0.0, -1.0e4])
SHAFT_MM = 220.0
# the parts' linear RGB base colours: a black insulated shaft, bare steel jaws, a grey plastic probe
SHAFT, JAW, PROBE = 0, 1, 2
PART_RGB = ((0.02, 0.02, 0.022), (0.45, 0.45, 0.47), (0.12, 0.12, 0.13))


@dataclass(frozen=True, eq=False)
class ToolMesh:
    kind: str
    vertices_mm: np.ndarray  # local frame: tip at the origin, shaft along +z
    faces: np.ndarray
    part: np.ndarray  # (N,) int: which part (SHAFT, JAW, PROBE) each vertex belongs to (parts share no vertex)


def _merge(parts, kinds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.util.concatenate(parts)
    part = np.concatenate([np.full(len(p.vertices), k) for p, k in zip(parts, kinds)])
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64), part


def tool_mesh(kind: str, shaft_radius_mm: float) -> ToolMesh:
    import trimesh

    r = shaft_radius_mm
    shaft = trimesh.creation.cylinder(radius=r, height=SHAFT_MM, sections=24)
    shaft.apply_translation([0, 0, SHAFT_MM / 2 + (0 if kind == "grasper" else 6)])
    if kind == "probe":  # a rounded block with the transducer face at the tip
        block = trimesh.creation.box(extents=[3.2 * r, 5.5 * r, 8.0])
        block.apply_translation([0, 0, 4.0])
        v, f, part = _merge([shaft, block], [SHAFT, PROBE])
    else:
        jaws = []
        for side in (-1, 1):
            jaw = trimesh.creation.box(extents=[0.6 * r, 1.4 * r, 10.0])
            rot = trimesh.transformations.rotation_matrix(np.radians(12 * side), [0, 1, 0])
            jaw.apply_transform(rot)
            jaw.apply_translation([side * 0.6 * r, 0, 5.0])
            jaws.append(jaw)
        v, f, part = _merge([shaft, *jaws], [SHAFT, JAW, JAW])
    return ToolMesh(kind, v, f, part)


@dataclass(frozen=True)
class ToolPass:
    kind: str
    start_s: float
    duration_s: float
    entry_mm: tuple[float, float, float]  # tip positions (world) at the pass start and end
    exit_mm: tuple[float, float, float]
    axis: tuple[float, float, float]  # unit vector from the tip up the shaft
    touch_mm: float  # 0: passes over; > 0: dips this far below the rest surface mid-pass
    dwell_s: float = 0.0  # of duration_s, spent stopped mid-pass

    SWAY_MM = 1.5  # a hand holding a tool still: it sways along the path by this much at SWAY_HZ
    SWAY_HZ = 0.5
    CLEARANCE_MM = 0.5  # a passing tip rides over tissue higher than its path by at least this much

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s <= self.start_s + self.duration_s

    def tip(self, t_s: float, surface_z: Callable[[float, float], float]) -> np.ndarray:
        """The tip's position; surface_z gives the rest height of the tissue under (x, y)."""
        travel_s = self.duration_s - self.dwell_s
        t = t_s - self.start_s
        dwell_t = np.clip(t - travel_s / 2, 0, self.dwell_s)  # time spent stopped so far
        s = np.clip((t - dwell_t) / travel_s, 0, 1)
        a, b = np.array(self.entry_mm), np.array(self.exit_mm)
        p = (1 - s) * a + s * b
        if 0 < dwell_t < self.dwell_s:  # the sway fades in and out, so the tip does not jump
            sway = np.sin(2 * np.pi * self.SWAY_HZ * dwell_t) * np.sin(np.pi * dwell_t / self.dwell_s)
            p += self.SWAY_MM * sway * (b - a) / np.linalg.norm(b - a)
        under = surface_z(p[0], p[1])
        p[2] = max(p[2], under + self.CLEARANCE_MM)  # over a lobe or a bump, not through it
        if self.touch_mm > 0:
            dip = np.sin(np.pi * s) ** 4  # reaches the surface only around mid-pass
            p[2] = (1 - dip) * p[2] + dip * (under - self.touch_mm)
        return p


def sample_passes(spec: ToolsSpec, duration_s: float, target_mm: np.ndarray, reach_mm: float,
                  rng: np.random.Generator) -> list[ToolPass]:
    """Passes at the spec's rate (at least one if the rate is positive), one per equal slot of the video."""
    rate = uniform(rng, spec.passes_per_min)
    n = max(1, int(round(rate * duration_s / 60))) if rate > 0 else 0
    passes = []
    for i in range(n):
        kind = spec.kind if spec.kind != "mixed" else str(rng.choice(["grasper", "probe"]))
        dwell = uniform(rng, spec.dwell_s)
        dur = min(uniform(rng, spec.pass_s) + dwell, duration_s)
        dwell = min(dwell, 0.8 * dur)
        slot = duration_s / n
        start = i * slot + rng.uniform(0, max(slot - dur, 0))
        ang = rng.uniform(0, 2 * np.pi)
        d = np.array([np.cos(ang), np.sin(ang), 0.0])
        h = uniform(rng, spec.height_mm)
        side = uniform(rng, spec.offset_mm) * rng.choice([-1.0, 1.0])
        over = target_mm + side * np.array([-d[1], d[0], 0.0])  # the path passes `side` mm beside the target
        entry = over - reach_mm * d + np.array([0, 0, h])
        exit_ = over + reach_mm * d + np.array([0, 0, h])
        elev = np.radians(uniform(rng, spec.elevation_deg))
        a = ang + np.pi + rng.choice([-1.0, 1.0]) * np.radians(uniform(rng, spec.sweep_deg))
        back = np.array([np.cos(a), np.sin(a), 0.0])  # the shaft's direction from the tip, seen from above
        axis = back * np.cos(elev) + np.array([0, 0, np.sin(elev)])
        touch = uniform(rng, spec.push_mm) if rng.random() < spec.touch_fraction else 0.0
        passes.append(ToolPass(kind, float(start), float(dur), tuple(map(float, entry)), tuple(map(float, exit_)),
                               tuple(map(float, axis)), float(touch), float(dwell)))
    return passes


def rotation_to(axis: np.ndarray) -> np.ndarray:
    """Rotation taking local +z to `axis`."""
    z = axis / np.linalg.norm(axis)
    x = np.cross([0.0, 1.0, 0.0], z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], 1)


def tool_vertices(mesh: ToolMesh, tp: ToolPass, t_s: float, surface_z: Callable[[float, float], float]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """World vertices of a tool at time t, and its tip (parked far away when not in its pass)."""
    if not tp.active(t_s):
        return mesh.vertices_mm + PARK_MM, PARK_MM
    tip = tp.tip(t_s, surface_z)
    return mesh.vertices_mm @ rotation_to(np.array(tp.axis)).T + tip, tip
