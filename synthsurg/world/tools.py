"""Instruments (graspers and a clip applier whose jaws open and close, a hook cautery, a suction cannula,
a needle driver holding a curved needle whose thread runs through a stitch in the tissue, an ultrasound
probe) and their passes.

A pass enters the field from outside, sweeps over (or beside) the target at a few mm height
(optionally dipping to touch and push the tissue, optionally stopping there a while to work) and
leaves. Outside its pass a tool is parked far below the tissue, where no camera sees it.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import ToolsSpec

PARK_MM = np.array([0.0, 0.0, -1.0e4])
SHAFT_MM = 220.0
# the parts' linear RGB base colours, specular roughness and metalness: a black insulated shaft (smooth enough
# to show a specular line along it), bare steel jaws and tips, a grey plastic probe, a titanium clip
SHAFT, JAW, PROBE, CLIP, THREAD = 0, 1, 2, 3, 4
PART_RGB = ((0.02, 0.02, 0.022), (0.45, 0.45, 0.47), (0.12, 0.12, 0.13), (0.55, 0.45, 0.30), (0.10, 0.04, 0.22))
PART_ROUGHNESS = (0.18, 0.30, 0.40, 0.25, 0.45)
PART_METALLIC = (0.0, 1.0, 0.2, 1.0, 0.0)
HAND_INSTRUMENTS = ("grasper", "maryland", "hook", "suction", "clip_applier", "needle_driver")
KINDS = HAND_INSTRUMENTS + ("probe",)
JAW_MM = {"grasper": 11.0, "maryland": 10.0, "clip_applier": 7.0, "needle_driver": 8.0}  # jaw length (hinge to tip)
SUTURE = "suture"  # the needle a needle driver holds and its thread: an occluder of its own (event n_o)
GAUZE = "gauze"  # a gauze swab a grasper lays on the tissue and lifts off: an occluder of its own (event g_o)
GAUZE_MM, GAUZE_GRID, GAUZE_LIFT_MM = 24.0, 21, 0.3  # its side, vertices per side, and how far over the tissue
NEEDLE_RADIUS_MM, NEEDLE_WIRE_MM, THREAD_MM = 6.0, 0.35, 0.2  # the needle's curve and wire, the thread's radius
THREAD_RINGS, THREAD_SECTORS, NEEDLE_RINGS = 64, 6, 24
# a stitch: of the thread's rings, those through the tissue and those of the loose end beyond it; the bite (from
# where the thread goes in to where it comes out), how deep it runs, the loose end's length and how much of it
# the pull draws through over a pass
STITCH_RINGS, TAIL_RINGS = 8, 16
BITE_MM, STITCH_DEPTH_MM, TAIL_MM, PULL = 5.0, 1.5, 18.0, 0.6
CLEVIS_MM = 5.0  # the steel joint between the jaws' hinge and the shaft
JAW_OPEN_DEG = {"grasper": 30.0, "maryland": 28.0, "clip_applier": 18.0}  # each jaw, fully open


@dataclass(frozen=True, eq=False)
class ToolMesh:
    kind: str
    vertices_mm: np.ndarray  # local frame: tip at the origin, shaft along +z (jaws closed)
    faces: np.ndarray
    part: np.ndarray  # (N,) int: which part (SHAFT, JAW, PROBE, CLIP) each vertex belongs to (parts share no vertex)
    jaw: np.ndarray | None = None  # (N,) +1 / -1: the vertex turns with the upper / lower jaw about the hinge, 0: not
    uv: np.ndarray | None = None  # (N, 2) texture coordinates of a textured tool (the gauze's weave); None: per part

    @property
    def hinge_mm(self) -> float:
        return JAW_MM.get(self.kind, 0.0)

    def opened(self, angle_deg: float) -> np.ndarray:
        """Local vertices with each jaw turned open by angle_deg about the hinge (the local x axis at z = hinge_mm)."""
        if self.jaw is None or angle_deg == 0:
            return self.vertices_mm
        v = self.vertices_mm.copy()
        for side in (-1, 1):
            m = self.jaw == side
            a = np.radians(angle_deg) * side
            y, z = v[m, 1], v[m, 2] - self.hinge_mm
            v[m, 1] = np.cos(a) * y - np.sin(a) * z
            v[m, 2] = np.sin(a) * y + np.cos(a) * z + self.hinge_mm
        return v


def _merge(parts, kinds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.util.concatenate(parts)
    part = np.concatenate([np.full(len(p.vertices), k) for p, k in zip(parts, kinds)])
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64), part


def _jaw(length_mm: float, width_mm: float, thick_mm: float, curve_mm: float, side: int):
    """One jaw from its hinge (z = length_mm) to the tip (z = 0): a box tapered towards the tip, lying on
    the `side` of the y = 0 plane, bent sideways (x) by curve_mm at the tip (Maryland)."""
    import trimesh

    jaw = trimesh.creation.box(extents=[width_mm, thick_mm, length_mm])
    jaw = jaw.subdivide().subdivide()
    v = np.asarray(jaw.vertices, np.float64).copy()
    v[:, 2] += length_mm / 2
    taper = 0.45 + 0.55 * v[:, 2] / length_mm  # narrower at the tip
    v[:, 0] *= taper
    v[:, 1] = (v[:, 1] + thick_mm / 2) * taper * side  # the closing faces meet at y = 0
    v[:, 0] += curve_mm * (1 - v[:, 2] / length_mm) ** 2
    jaw.vertices = v
    return jaw


def _probe_mesh(r: float) -> ToolMesh:
    """An ultrasound probe: a rounded block with the transducer face at the tip."""
    import trimesh

    shaft = trimesh.creation.cylinder(radius=r, height=SHAFT_MM, sections=24)
    shaft.apply_translation([0, 0, SHAFT_MM / 2 + 6])
    block = trimesh.creation.box(extents=[3.2 * r, 5.5 * r, 8.0])
    block.apply_translation([0, 0, 4.0])
    v, f, part = _merge([shaft, block], [SHAFT, PROBE])
    return ToolMesh("probe", v, f, part)


def _suction_mesh(r: float) -> ToolMesh:
    """A suction-irrigation cannula: a steel tube with a bevelled tip, as wide as the shaft."""
    import trimesh

    tube = trimesh.creation.cylinder(radius=0.8 * r, height=40.0, sections=24)
    tube.apply_translation([0, 0, 20.0])
    shaft = trimesh.creation.cylinder(radius=r, height=SHAFT_MM, sections=24)
    shaft.apply_translation([0, 0, SHAFT_MM / 2 + 40.0])
    v, f, part = _merge([tube, shaft], [JAW, SHAFT])
    v = v.copy()
    tip = v[:, 2] < 1e-6
    v[tip, 2] = 0.5 * r * (1 + v[tip, 0] / (0.8 * r))  # the bevel
    return ToolMesh("suction", v, f, part)


def _hook_mesh(r: float) -> ToolMesh:
    """A hook cautery: an L-shaped steel wire out of a slimmer insulated shaft."""
    import trimesh

    wire = trimesh.creation.cylinder(radius=0.35, height=9.0, sections=12)
    wire.apply_translation([0, 0, 4.5 + 0.35])
    foot = trimesh.creation.cylinder(radius=0.35, height=3.5, sections=12)
    foot.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    foot.apply_translation([1.75 - 0.35, 0, 0.35])
    shaft = trimesh.creation.cylinder(radius=0.7 * r, height=SHAFT_MM, sections=24)
    shaft.apply_translation([0, 0, SHAFT_MM / 2 + 9.0])
    v, f, part = _merge([wire, foot, shaft], [JAW, JAW, SHAFT])
    return ToolMesh("hook", v, f, part)


JAW_SHAPE = {"grasper": (1.3, 0.55, 0.0), "maryland": (0.8, 0.45, 0.5), "clip_applier": (1.1, 0.5, 0.0),
             "needle_driver": (0.9, 0.5, 0.0)}
"""A jawed instrument's jaw width, thickness and sideways curve at the tip, in shaft radii."""


def _jawed_mesh(kind: str, r: float) -> ToolMesh:
    """Two jaws (JAW_MM long, JAW_SHAPE) on a clevis and the shaft; a clip applier holds a titanium clip."""
    import trimesh

    length = JAW_MM[kind]
    width, thick, curve = (k * r for k in JAW_SHAPE[kind])
    meshes = [_jaw(length, width, thick, curve, side) for side in (1, -1)]
    kinds, jaw_side = [JAW, JAW], [1, -1]
    clevis = trimesh.creation.cylinder(radius=0.85 * r, height=CLEVIS_MM, sections=24)
    clevis.apply_translation([0, 0, length + CLEVIS_MM / 2])
    shaft = trimesh.creation.cylinder(radius=r, height=SHAFT_MM, sections=24)
    shaft.apply_translation([0, 0, SHAFT_MM / 2 + length + CLEVIS_MM])
    meshes += [clevis, shaft]
    kinds += [JAW, SHAFT]
    jaw_side += [0, 0]
    if kind == "clip_applier":  # a titanium clip (a thin plate) held between the jaws' tips
        clip = trimesh.creation.box(extents=[0.9 * width, 0.5, 4.0])
        clip.apply_translation([0, 0, 2.5])
        meshes.append(clip)
        kinds.append(CLIP)
        jaw_side.append(0)
    v, f, part = _merge(meshes, kinds)
    jaw = np.concatenate([np.full(len(m.vertices), s) for m, s in zip(meshes, jaw_side)])
    return ToolMesh(kind, v, f, part, jaw)


def tool_mesh(kind: str, shaft_radius_mm: float) -> ToolMesh:
    """An instrument's mesh in its local frame, by kind (MESH_BUILDERS): a Cadiere grasper (long, broad jaws),
    a Maryland dissector (curved, slender jaws), a hook cautery, a suction-irrigation cannula, a clip applier
    (short jaws holding a titanium clip), a needle driver, an ultrasound probe; or a suture or gauze occluder."""
    build = MESH_BUILDERS.get(kind)
    if build is None:
        raise ValueError(f"unknown instrument kind {kind!r}")
    return build(shaft_radius_mm)


def _tube_faces(rings: int, sectors: int, first: int = 0) -> np.ndarray:
    """Faces of an open tube of `rings` rings of `sectors` vertices (ring-major), outward for a counter-clockwise
    ring around a line running from ring 0 onwards."""
    j = np.arange(sectors)
    i = np.arange(rings - 1)[:, None]
    a, b = first + i * sectors + j, first + i * sectors + (j + 1) % sectors
    return np.concatenate([np.stack([a, b, b + sectors], -1).reshape(-1, 3),
                           np.stack([a, b + sectors, a + sectors], -1).reshape(-1, 3)]).astype(np.int64)


def tube_vertices(line_mm: np.ndarray, radius_mm: float, sectors: int) -> np.ndarray:
    """Rings of `sectors` vertices around a polyline (n, 3), each ring in the plane normal to the line there."""
    t = np.gradient(line_mm, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    ref = np.where(np.abs(t[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(t, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(t, u)
    phi = 2 * np.pi * np.arange(sectors) / sectors
    ring = np.cos(phi)[None, :, None] * u[:, None, :] + np.sin(phi)[None, :, None] * w[:, None, :]
    return (line_mm[:, None, :] + radius_mm * ring).reshape(-1, 3)


def needle_line_mm() -> np.ndarray:
    """The needle's centre line in the driver's frame: a 3/8 circle of NEEDLE_RADIUS_MM held at its middle
    by the jaws' tip (the origin), across the jaws (x) and curving away from the shaft (-z)."""
    phi = np.linspace(np.pi / 2 - 3 * np.pi / 8, np.pi / 2 + 3 * np.pi / 8, NEEDLE_RINGS)
    r = NEEDLE_RADIUS_MM
    return np.stack([r * np.cos(phi), np.zeros_like(phi), 1.0 - r * (1 - np.sin(phi))], 1)


def suture_mesh() -> ToolMesh:
    """The needle (steel) and its thread (dyed violet), as one occluder: fixed topology, vertices per frame
    (suture_vertices). The rest vertices lie along the needle and a straight thread."""
    needle = tube_vertices(needle_line_mm(), NEEDLE_WIRE_MM, THREAD_SECTORS)
    tail = needle_line_mm()[-1]
    thread = tube_vertices(tail + np.outer(np.linspace(0, 40, THREAD_RINGS), [1.0, 0, 0]), THREAD_MM, THREAD_SECTORS)
    v = np.concatenate([needle, thread])
    f = np.concatenate([_tube_faces(NEEDLE_RINGS, THREAD_SECTORS), _tube_faces(THREAD_RINGS, THREAD_SECTORS, len(needle))])
    part = np.concatenate([np.full(len(needle), JAW), np.full(len(thread), THREAD)])
    return ToolMesh(SUTURE, v, f, part)


def gauze_mesh() -> ToolMesh:
    """A square swab of GAUZE_MM, a grid of GAUZE_GRID x GAUZE_GRID vertices, flat at rest (the pinch at its
    middle at the origin); its uv spans the weave texture once. Both faces are rendered (a thin sheet)."""
    from synthsurg.world.tissue import grid_faces

    a = np.linspace(0, 1, GAUZE_GRID)
    u, v = np.meshgrid(a, a)
    rest = np.stack([(u.ravel() - 0.5) * GAUZE_MM, (v.ravel() - 0.5) * GAUZE_MM, np.zeros(u.size)], 1)
    return ToolMesh(GAUZE, rest, grid_faces(GAUZE_GRID), np.full(len(rest), THREAD), None,
                    np.column_stack([u.ravel(), v.ravel()]))


MESH_BUILDERS: dict[str, Callable[[float], ToolMesh]] = {
    "probe": _probe_mesh, "suction": _suction_mesh, "hook": _hook_mesh,
    **{kind: functools.partial(_jawed_mesh, kind) for kind in JAW_MM},
    SUTURE: lambda r: suture_mesh(), GAUZE: lambda r: gauze_mesh(),
}
"""tool_mesh's builder per kind, each called with the shaft radius (mm)."""


def hang_mm(pinch_mm: np.ndarray, surface_z) -> float:
    """How far a swab pinched at pinch_mm hangs below the pinch before it reaches the tissue (0: laid flat)."""
    return max(float(pinch_mm[2] - surface_z(pinch_mm[0], pinch_mm[1])) - GAUZE_LIFT_MM, 0.0)


def gauze_vertices(mesh: ToolMesh, pinch_mm: np.ndarray, heading_rad: float, surface_z) -> np.ndarray:
    """The swab pinched at its middle at pinch_mm: the cloth within the pinch's height over the tissue hangs
    below it (flaring a little), the rest lies on the tissue around it, GAUZE_LIFT_MM over it; laid flat
    once the pinch is down (surface_z: the tissue's height now). Continuous where the hanging part meets the
    tissue. Where an edge of the cloth would cut through the tissue (over an organ's shoulder) its ends are
    raised to clear it, so the cloth spans the shoulder like a tent (clear_edges)."""
    c, s_ = np.cos(heading_rad), np.sin(heading_rad)
    q = mesh.vertices_mm[:, :2] @ np.array([[c, s_], [-s_, c]])  # the flat sheet's offsets, turned to the heading
    r = np.linalg.norm(q, axis=1)
    unit = q / np.maximum(r, 1e-9)[:, None]
    h = hang_mm(pinch_mm, surface_z)
    hanging = r <= h
    out_r = np.where(hanging, 0.25 * r, 0.25 * h + (r - h))
    xy = pinch_mm[:2] + unit * out_r[:, None]
    on_tissue = surface_z(xy[:, 0], xy[:, 1]) + GAUZE_LIFT_MM  # surface_z takes arrays of points
    z = np.where(hanging, np.maximum(pinch_mm[2] - r, on_tissue), on_tissue)
    return clear_edges(np.column_stack([xy, z]), GAUZE_GRID, surface_z)


def clear_edges(vertices_mm: np.ndarray, grid: int, surface_z) -> np.ndarray:
    """A grid x grid sheet's vertices, each raised by the most that the middle of any of its edges (along
    rows, columns and both diagonals) lies below GAUZE_LIFT_MM over the tissue: on a plane or a hollow
    nothing moves; over a shoulder between two vertices both rise until that edge's middle clears it."""
    g = vertices_mm.reshape(grid, grid, 3)
    rise = np.zeros((grid, grid))
    head, tail, every = slice(0, -1), slice(1, None), slice(None)
    for a, b in (((every, head), (every, tail)), ((head, every), (tail, every)), ((head, head), (tail, tail)),
                 ((head, tail), (tail, head))):
        mid = (g[a] + g[b]) / 2
        short = np.maximum(surface_z(mid[..., 0], mid[..., 1]) + GAUZE_LIFT_MM - mid[..., 2], 0)
        np.maximum(rise[a], short, out=rise[a])
        np.maximum(rise[b], short, out=rise[b])
    return vertices_mm + np.column_stack([np.zeros((grid * grid, 2)), rise.ravel()])


def thread_line_mm(tail_mm: np.ndarray, anchor_mm: np.ndarray, sag: float, rings: int) -> np.ndarray:
    """The thread from the needle's tail to where it enters the tissue: a quadratic Bezier through `rings` points
    whose middle control point hangs `sag` of the span below the chord (the thread droops over the tissue)."""
    span = np.linalg.norm(anchor_mm - tail_mm)
    mid = (tail_mm + anchor_mm) / 2 - np.array([0.0, 0.0, sag * span])
    s = np.linspace(0, 1, rings)[:, None]
    return (1 - s) ** 2 * tail_mm + 2 * s * (1 - s) * mid + s ** 2 * anchor_mm


def thread_course_mm(needle_tail_mm: np.ndarray, tp: ToolPass, t_s: float, surface_z) -> np.ndarray:
    """The thread's centre line (THREAD_RINGS points) at t_s through a stitch: from the needle's tail, drooping
    to lie on the tissue, into it at the anchor, STITCH_DEPTH_MM deep at most through it, out at the stitch's
    exit, and on as a loose end lying on the tissue away from the stitch, which the pull shortens from TAIL_MM
    by PULL of it over the pass (surface_z: the tissue's height now; the stitch's x, y are held)."""
    lie = THREAD_MM + 0.3  # a lying thread's centre over the tissue
    a, b = np.array(tp.anchor_mm[:2]), np.array(tp.stitch_mm[:2])
    free = thread_line_mm(needle_tail_mm, np.append(a, surface_z(a[0], a[1])), 0.25,
                          THREAD_RINGS - STITCH_RINGS - TAIL_RINGS)
    free[:-1, 2] = np.maximum(free[:-1, 2], surface_z(free[:-1, 0], free[:-1, 1]) + lie)  # over the tissue
    s = np.arange(1, STITCH_RINGS + 1) / (STITCH_RINGS + 1)
    through = a + np.outer(s, b - a)
    through = np.column_stack([through, surface_z(through[:, 0], through[:, 1]) - STITCH_DEPTH_MM * np.sin(np.pi * s)])
    pulled = np.clip((t_s - tp.start_s) / tp.duration_s, 0, 1)
    s = np.linspace(0, 1, TAIL_RINGS)
    loose = b + np.outer(s, (b - a) / np.linalg.norm(b - a)) * TAIL_MM * (1 - PULL * pulled)
    loose = np.column_stack([loose, surface_z(loose[:, 0], loose[:, 1]) + np.where(s > 0, lie, 0.0)])
    return np.concatenate([free, through, loose])


@dataclass(frozen=True)
class ToolPass:
    kind: str
    start_s: float
    duration_s: float
    entry_mm: tuple[float, float, float]  # tip positions (world) at the pass start and end
    exit_mm: tuple[float, float, float]
    axis: tuple[float, float, float]  # unit vector from the tip up the shaft
    touch_mm: float  # 0: passes over; > 0: dips this far below the tissue's surface (where it is then) mid-pass
    dwell_s: float = 0.0  # of duration_s, spent stopped mid-pass
    jaw_hz: float = 0.0  # the jaws open and close this often (0: they stay closed)
    anchor_mm: tuple[float, float, float] | None = None  # suture: where its thread enters the tissue, and where
    stitch_mm: tuple[float, float, float] | None = None  # it comes out again (x, y held; heights follow the tissue)

    SWAY_MM = 1.5  # a hand holding a tool still: it sways along the path by this much at SWAY_HZ
    SWAY_HZ = 0.5
    CLEARANCE_MM = 0.5  # a passing tip rides over tissue higher than its path by at least this much

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s <= self.start_s + self.duration_s

    def jaw_deg(self, t_s: float) -> float:
        """How far each jaw is open: closed at the pass's start, opening and closing jaw_hz times a second."""
        if not self.jaw_hz:
            return 0.0
        return JAW_OPEN_DEG.get(self.kind, 0.0) * float(0.5 - 0.5 * np.cos(2 * np.pi * self.jaw_hz * (t_s - self.start_s)))

    def tip(self, t_s: float, surface_z: Callable[[float, float], float]) -> np.ndarray:
        """The tip's position; surface_z gives the height of the tissue under (x, y) at t_s."""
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
        kind = {"mixed": lambda: str(rng.choice(["grasper", "probe"])),
                "instruments": lambda: str(rng.choice(HAND_INSTRUMENTS))}.get(spec.kind, lambda: spec.kind)()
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
        jaw_hz = uniform(rng, spec.jaw_hz) if kind in JAW_MM and kind != "needle_driver" else 0.0
        passes.append(ToolPass(kind, float(start), float(dur), tuple(map(float, entry)), tuple(map(float, exit_)),
                               tuple(map(float, axis)), float(touch), float(dwell), float(jaw_hz)))
        if kind == "grasper" and spec.gauze and rng.random() < spec.gauze:  # it carries a swab: lays it, lifts it
            passes[-1] = dataclasses.replace(passes[-1], touch_mm=0.05, dwell_s=max(passes[-1].dwell_s, 0.4 * dur),
                                             jaw_hz=0.0)  # down to the tissue mid-pass, holding it there
            passes.append(dataclasses.replace(passes[-1], kind=GAUZE))
        if kind == "needle_driver":  # its needle and thread, entering the tissue beside the target
            passes.append(dataclasses.replace(passes[-1], kind=SUTURE, touch_mm=0.0,
                                              anchor_mm=tuple(map(float, over - 8.0 * d)),
                                              stitch_mm=tuple(map(float, over - (8.0 + BITE_MM) * d))))
    return passes


def swabs_to_bleeding(passes: list[ToolPass], bleeds) -> list[ToolPass]:
    """The passes with each swab (and the grasper that carries it: the pass before it, on the same path) moved
    sideways so that its pinch comes down on the nearest source still bleeding then (a swab is laid where it
    bleeds), if any. bleeds: world.blood's (Bleed: x_mm, y_mm, radius_mm(t)); no random draw, so nothing
    else changes."""
    out = list(passes)
    for i, tp in enumerate(passes):
        if tp.kind != GAUZE:
            continue
        t_mid = tp.start_s + tp.duration_s / 2
        mid = (np.array(tp.entry_mm) + np.array(tp.exit_mm))[:2] / 2  # where the pinch comes down
        sources = np.array([(b.x_mm, b.y_mm) for b in bleeds if b.radius_mm(t_mid) > 0]).reshape(-1, 2)
        if not len(sources):
            continue
        shift = np.append(sources[np.argmin(np.linalg.norm(sources - mid, axis=1))] - mid, 0.0)
        carrier = i > 0 and (passes[i - 1].entry_mm, passes[i - 1].exit_mm) == (tp.entry_mm, tp.exit_mm)
        for k in (i - 1, i) if carrier else (i,):
            out[k] = dataclasses.replace(passes[k], entry_mm=tuple(map(float, passes[k].entry_mm + shift)),
                                         exit_mm=tuple(map(float, passes[k].exit_mm + shift)))
    return out


def rotation_to(axis: np.ndarray) -> np.ndarray:
    """Rotation taking local +z to `axis`."""
    z = axis / np.linalg.norm(axis)
    x = np.cross([0.0, 1.0, 0.0], z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], 1)


def tool_vertices(mesh: ToolMesh, tp: ToolPass, t_s: float, surface_z: Callable
                  ) -> tuple[np.ndarray, np.ndarray]:
    """World vertices of a tool at time t, and its tip (parked far away when not in its pass)."""
    if not tp.active(t_s):
        return mesh.vertices_mm + PARK_MM, PARK_MM
    tip = tp.tip(t_s, surface_z)
    rot = rotation_to(np.array(tp.axis))
    if mesh.kind == SUTURE:
        return suture_vertices(tip, rot, tp, t_s, surface_z), tip
    if mesh.kind == GAUZE:  # pinched at the grasper's jaws, turned with its shaft
        return gauze_vertices(mesh, tip, float(np.arctan2(tp.axis[1], tp.axis[0])), surface_z), tip
    return mesh.opened(tp.jaw_deg(t_s)) @ rot.T + tip, tip


def suture_vertices(tip_mm: np.ndarray, rot: np.ndarray, tp: ToolPass, t_s: float, surface_z) -> np.ndarray:
    """The needle in the driver's jaws (at its tip, in its frame) and the thread from the needle's tail through
    its stitch (thread_course_mm; surface_z: the tissue's height now)."""
    needle = needle_line_mm() @ rot.T + tip_mm
    return np.concatenate([tube_vertices(needle, NEEDLE_WIRE_MM, THREAD_SECTORS),
                           tube_vertices(thread_course_mm(needle[-1], tp, t_s, surface_z), THREAD_MM, THREAD_SECTORS)])
