"""The world of one video: assets sampled once from the seed, and its state at any frame.

FrameState holds everything the renderer and the ground truth need for one frame, in world mm.
Tissue vertices are rounded to float32 (what the renderer gets) and kept as float64, so the
ground truth is computed on exactly the rendered surface.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from synthsurg.rng import child_rng, uniform
from synthsurg.spec import OpticsSpec, SceneSpec
from synthsurg.world.blood import BloodMap, sample_bleeds
from synthsurg.world.camera_path import camera_poses
from synthsurg.world.deform import DeformParams, deform, sample_deform, shift_bound_mm
from synthsurg.world.rig import StereoRig, make_rig
from synthsurg.world.organs import grid_height_mm, grid_nearest
from synthsurg.world.texture import PALETTES, TissueMaps, load_maps, periodic_noise, tissue_maps, with_vessels
from synthsurg.world.tissue import TissueMesh, make_tissue, with_organs
from synthsurg.world.soak import SOAK_STEP_S, sample_steps, soak_sample, stain
from synthsurg.world.tools import GAUZE, GAUZE_GRID, SUTURE, ToolMesh, ToolPass, hang_mm, sample_passes, \
    swabs_to_bleeding, tool_mesh, tool_vertices

SURFACE_STEPS = 3  # at most this many fixed-point steps to the rest point under a moved (x, y)


@dataclass(frozen=True, eq=False)
class FrameState:
    index: int
    t_s: float
    tissue_mm: np.ndarray  # (N, 3)
    tools_mm: tuple[np.ndarray, ...]  # per tool, (Ni, 3)
    world_from_left: np.ndarray  # 4x4, OpenCV camera axes
    world_from_right: np.ndarray
    world_from_light: np.ndarray  # spot light at the scope tip, looking along the view
    contacts: tuple[tuple[float, float, float], ...] = ()  # tool tips pressing the tissue: (x_mm, y_mm, depth_mm)
    blood: np.ndarray | None = None  # the blood map's coverage (world.blood), None without bleeding
    soak: np.ndarray | None = None  # the swabs' stains (World.gauze_soak), None without bleeding or a swab


@dataclass(frozen=True, eq=False)
class World:
    spec: SceneSpec
    rig: StereoRig
    tissue: TissueMesh
    maps: tuple[TissueMaps, ...]  # albedo, roughness, bump of each tissue part (tissue.parts)
    deform: DeformParams
    tool_meshes: tuple[ToolMesh, ...]
    passes: tuple[ToolPass, ...]
    poses: np.ndarray  # (n_frames, 4, 4) world-from-left
    target_mm: np.ndarray  # where the camera first looks
    blood: BloodMap | None = None  # None: no bleeding in this video
    gloss: float = 1.0  # this video's specular roughness is divided by this
    # the swabs' soak samples met so far, by (tool, step), and a finished pass's stain, by (tool, "end"): a cache
    # (each is a pure function of its time)
    _soak_samples: dict = dataclasses.field(default_factory=dict, init=False, repr=False)
    _contacts: dict = dataclasses.field(default_factory=dict, init=False, repr=False)  # by time: contacts()' cache

    @property
    def n_frames(self) -> int:
        return len(self.poses)

    @property
    def occluders(self) -> tuple[str, ...]:
        """What each tool is as an occluder, by its surface code - 1: `suture` (a needle and its thread, event
        n_o), `gauze` (a swab, event g_o) or `tool` (an instrument, event i_o)."""
        return tuple(m.kind if m.kind in (SUTURE, GAUZE) else "tool" for m in self.tool_meshes)

    @property
    def swabs(self) -> list[int]:
        """The indices of the tools that are gauze swabs, in tool order (their blocks of the stain map)."""
        return [i for i, m in enumerate(self.tool_meshes) if m.kind == GAUZE]

    def time_s(self, frame: int, offset_frames: float = 0.0) -> float:
        return frame / self.spec.video.fps_hz + offset_frames / self.spec.video.fps_hz

    def surface_z(self, x, y, t_s: float | None = None):
        """Height of the topmost tissue at (x, y), a float or an array for arrays of points: at rest (bilinear
        on the bed's grid), or at time t_s as the tissue has moved there, before any tool dents it (what a tool
        rides over and a swab or thread lies on): the height of the rest point that moves to (x, y)."""
        env, size = self.tissue.envelope_mm, self.spec.tissue.size_mm
        if t_s is None or self.deform.rigid:
            z = grid_height_mm(env, size, x, y)
            return float(z) if np.ndim(z) == 0 else z
        z = self._moved_under(x, y, t_s)[1][:, 2]
        return float(z[0]) if np.ndim(x) == 0 else z.reshape(np.shape(x))

    def rest_xy(self, x, y, t_s: float) -> np.ndarray:
        """(n, 2) the rest (x, y) of the topmost tissue that has moved to each of the n points (x, y) at t_s."""
        if self.deform.rigid:
            return np.column_stack([np.ravel(x), np.ravel(y)]).astype(np.float64)
        return self._moved_under(x, y, t_s)[0]

    def _moved_under(self, x, y, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The rest points (n, 2) of the topmost surface that move to (x, y) at t_s, and where they are then
        (n, 3), found in fixed-point steps: the motion is smooth and a few mm. At an organ's rim, where the
        organ slides away from or over what is beside it, the steps may settle on either side; the heights
        there are near the bed's."""
        env, size = self.tissue.envelope_mm, self.spec.tissue.size_mm
        xy = np.column_stack([np.ravel(x), np.ravel(y)]).astype(np.float64)
        rest = xy.copy()
        for step in range(SURFACE_STEPS + 1):
            moved = self._moved_surface(np.column_stack([rest, grid_height_mm(env, size, rest[:, 0], rest[:, 1])]), t_s)
            miss = xy - moved[:, :2]
            if step == SURFACE_STEPS or np.abs(miss).max() < 1e-4:  # within 0.1 um; a uniform slide takes one step
                break
            rest += miss
        return rest, moved

    def _moved_surface(self, rest_mm: np.ndarray, t_s: float) -> np.ndarray:
        """Rest points of the topmost surface moved to time t_s, each with the part topmost at its grid point."""
        top = self.tissue.top_part
        if top is None:
            return deform(rest_mm, t_s, self.deform)
        which = grid_nearest(top, self.spec.tissue.size_mm, rest_mm[:, 0], rest_mm[:, 1])
        out = np.empty_like(rest_mm)
        for k in np.unique(which):
            out[which == k] = deform(rest_mm[which == k], t_s, self._part_deform(self.tissue.parts[k]))
        return out

    def _part_deform(self, part) -> DeformParams:
        """The motion of one part: the bed's, with the part's own breathing slide on top."""
        slide = tuple(a + b for a, b in zip(self.deform.breathing_slide_mm, part.slide_mm))
        return dataclasses.replace(self.deform, breathing_slide_mm=slide)

    def pose_at(self, frame: int, offset_frames: float) -> np.ndarray:
        """World-from-left pose between frames (for sub-frame motion blur): linear in position,
        rotations blended and re-orthonormalised (they differ by a fraction of a degree per frame)."""
        if offset_frames == 0:
            return self.poses[frame]
        x = float(np.clip(frame + offset_frames, 0, self.n_frames - 1))
        a, s = int(np.floor(x)), x - np.floor(x)
        b = min(a + 1, self.n_frames - 1)
        m = (1 - s) * self.poses[a] + s * self.poses[b]
        u, _, vt = np.linalg.svd(m[:3, :3])
        m[:3, :3] = u @ vt
        return m

    def tissue_at(self, t_s: float, contacts=(), vertices: np.ndarray | None = None) -> np.ndarray:
        """Every part deformed; each organ slides over the bed by its own breathing slide on top of the bed's.
        vertices: only the vertices of these ascending indices, in their order (the same values: the motion is
        a function of each vertex alone)."""
        rest, parts = self.tissue.vertices_mm, self.tissue.parts
        if len(parts) == 1:
            return deform(rest if vertices is None else rest[vertices], t_s, self.deform, contacts)
        out = np.empty((len(rest) if vertices is None else len(vertices), 3))
        for part in parts:  # each part's rows of out, and its vertices
            rows = part.vertices if vertices is None else slice(*np.searchsorted(vertices, (part.vertices.start,
                                                                                             part.vertices.stop)))
            if rows.stop > rows.start:
                out[rows] = deform(rest[rows] if vertices is None else rest[vertices[rows]], t_s,
                                   self._part_deform(part), contacts)
        return out

    def shift_bound_mm(self, dent_mm: float = 0.0) -> float:
        """An upper bound of how far tissue_at moves any vertex from rest at any time, where the contacts' depths
        sum to at most dent_mm (deform.shift_bound_mm over the parts' motions)."""
        return max(shift_bound_mm(self._part_deform(part), dent_mm) for part in self.tissue.parts)

    def contacts(self, t_s: float) -> tuple[tuple[float, float, float], ...]:
        """The tool tips pressing the tissue at t_s: (x_mm, y_mm, depth_mm) (FrameState.contacts), cached by time
        (the cull's pass over the frames meets every time the frames meet again)."""
        if t_s not in self._contacts:
            def surface_now(x, y):  # the tissue where it is now, before any dent
                return self.surface_z(x, y, t_s)

            found = []
            for tp in self.passes:
                if tp.active(t_s) and tp.touch_mm > 0:  # a pass that does not touch keeps its clearance over it
                    tip = tp.tip(t_s, surface_now)  # where tool_vertices puts it
                    depth = surface_now(tip[0], tip[1]) - tip[2]
                    if depth > 0:
                        found.append((float(tip[0]), float(tip[1]), float(depth)))
            self._contacts[t_s] = tuple(found)
        return self._contacts[t_s]

    def eyes(self, frame: int, offset_frames: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """World-from-left and world-from-right at frame + offset_frames."""
        left = self.pose_at(frame, offset_frames)
        return left, left @ np.linalg.inv(self.rig.right_from_left())

    def gauze_soak(self, t_s: float) -> np.ndarray | None:
        """(SOAK_TEXELS, n SOAK_TEXELS) float32: the stain of each of the video's n swabs at t_s (world.soak),
        side by side in tool order; None without bleeding or without a swab."""
        swabs = self.swabs
        if self.blood is None or not swabs:
            return None
        maps = []
        for i in swabs:
            tp = self.passes[i]
            end = tp.start_s + tp.duration_s
            if t_s > end and (i, "end") in self._soak_samples:  # a finished pass's stain stays as it was
                maps.append(self._soak_samples[i, "end"])
                continue
            samples = [self._soak_sample(i, k) for k in sample_steps(tp.start_s, end, t_s)]
            if tp.active(t_s):
                samples.append(self._soak_sample(i, t_s))
            maps.append(stain(samples))
            if t_s > end:
                self._soak_samples[i, "end"] = maps[-1]
        return np.concatenate(maps, axis=1)

    def _soak_sample(self, tool: int, at) -> np.ndarray:
        """Swab `tool`'s soak sample at step `at` of its pass (an int, cached) or at the time `at` (a float)."""
        key = (tool, at) if isinstance(at, (int, np.integer)) else None
        if key in self._soak_samples:
            return self._soak_samples[key]
        mesh, tp = self.tool_meshes[tool], self.passes[tool]
        t = tp.start_s + at * SOAK_STEP_S if key else at

        def surface_now(x, y):
            return self.surface_z(x, y, t)

        v, pinch = tool_vertices(mesh, tp, t, surface_now)
        sample = soak_sample(v, GAUZE_GRID, tp.active(t) and hang_mm(pinch, surface_now) == 0,
                             lambda x, y: self.rest_xy(x, y, t), lambda x, y: self.blood.at(x, y, t))
        if key:
            self._soak_samples[key] = sample
        return sample

    def state(self, frame: int, offset_frames: float = 0.0, blood: bool = True) -> FrameState:
        """The world at frame + offset_frames (offsets within a frame's exposure, for motion blur); blood=False
        leaves out the blood map and the swabs' stains (None), which only the images need, for a pass over the
        geometry alone."""
        t = self.time_s(frame, offset_frames)

        def surface_now(x, y):  # the tissue where it is now: tools ride over it, a swab and a thread lie on it
            return self.surface_z(x, y, t)

        tools_mm = [tool_vertices(mesh, tp, t, surface_now)[0].astype(np.float32).astype(np.float64)
                    for mesh, tp in zip(self.tool_meshes, self.passes)]
        contacts = self.contacts(t)
        tissue = self.tissue_at(t, contacts).astype(np.float32).astype(np.float64)
        left, right = self.eyes(frame, offset_frames)
        light = left.copy()
        light[:3, 3] = (left[:3, 3] + right[:3, 3]) / 2
        coverage = self.blood.image(t) if blood and self.blood is not None else None
        soak = self.gauze_soak(t) if blood else None
        return FrameState(frame, t, tissue, tuple(tools_mm), left, right, light, tuple(contacts), coverage, soak)


def subframe_offsets(optics: OpticsSpec) -> tuple[float, ...]:
    """The offsets (in frames) of a blurred frame's sub-frames, spread over the exposure; (0,) without blur."""
    if not optics.motion_blur_px:
        return (0.0,)
    n = optics.motion_blur_subframes
    return tuple(((j + 0.5) / n - 0.5) * optics.shutter for j in range(n))


def build_world(spec: SceneSpec, seed: int, video: int) -> World:
    """Everything random about one video, drawn from named child generators of (seed, video)."""
    def rng(part: str) -> np.random.Generator:
        return child_rng(seed, "video", video, part)

    rig = make_rig(spec.rig, spec.video, rng("rig"))
    t = spec.tissue
    tissue = with_organs(make_tissue(t, rng("tissue")), spec.organs, t.size_mm, spec.organs.solid_texture, rng("organs"))
    procedural = t.texture == "procedural"
    bed_palette = t.palette if procedural else t.texture  # the library's textures are named after their palettes
    bed = tissue_maps(rng("texture"), t.texture_px, PALETTES[bed_palette]) if procedural else load_maps(t.texture)
    look = rng("appearance")  # domain randomisation, the same for every part of the video
    o = spec.organs
    hue, saturation, gloss, density = (uniform(look, r) for r in (o.hue_deg, o.saturation, o.gloss, o.vessel_density))
    vessels = rng("vessels")

    def appearance(name: str | None) -> TissueMaps:  # a part's texture (None: the bed's) as this video draws it
        maps, palette = (bed, bed_palette) if name is None else (load_maps(name), name)
        return with_vessels(maps, PALETTES[palette].vessel, density, vessels, hue, saturation)

    looks = {name: appearance(name) for name in dict.fromkeys(p.texture for p in tissue.parts)}  # parts share one
    maps = tuple(looks[p.texture] for p in tissue.parts)
    times = np.arange(spec.video.n_frames) / spec.video.fps_hz
    world = World(spec, rig, tissue, maps, sample_deform(spec.motion, spec.tissue.size_mm, rng("deform")),
                  (), (), np.zeros((spec.video.n_frames, 4, 4)), np.zeros(3), gloss=gloss)
    poses = camera_poses(spec.camera, times, rng("camera"), world.surface_z)
    # the camera's first target: where its optical axis meets the rest surface
    eye, axis = poses[0][:3, 3], poses[0][:3, 2]
    s = (eye[2] - world.surface_z(eye[0], eye[1])) / max(-axis[2], 1e-6)
    for _ in range(5):
        p = eye + s * axis
        s += (world.surface_z(p[0], p[1]) - p[2]) / min(axis[2], -1e-6)
    target = eye + s * axis
    target[2] = world.surface_z(target[0], target[1])
    reach = 1.5 * spec.camera.distance_mm[1] * np.tan(np.radians(spec.rig.hfov_deg[1]) / 2) + 20
    passes = sample_passes(spec.tools, times[-1] + 1 / spec.video.fps_hz, target, reach, rng("tools"))
    meshes = tuple(tool_mesh(p.kind, spec.tools.shaft_radius_mm) for p in passes)
    blood = blood_map(spec, world.n_frames / spec.video.fps_hz, target, world.surface_z, rng("blood"))
    if blood is not None:
        passes = swabs_to_bleeding(passes, blood.bleeds)
    return World(spec, rig, tissue, maps, world.deform, meshes, tuple(passes), poses, target, blood, gloss)


def blood_map(spec: SceneSpec, duration_s: float, target_mm: np.ndarray, surface_z, rng: np.random.Generator
              ) -> BloodMap | None:
    bleeds = sample_bleeds(spec.blood, duration_s, target_mm, surface_z, rng)
    if not bleeds:
        return None
    texels = int(np.ceil(spec.tissue.size_mm / spec.blood.texel_mm))
    return BloodMap(bleeds, spec.tissue.size_mm, texels, 2 * periodic_noise(rng, texels, 2.0, 8) - 1)
