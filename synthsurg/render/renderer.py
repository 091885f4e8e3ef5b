"""Mitsuba 3 stereo renderer: the scene is built once per video and updated per frame.

Only this module (with mitsuba_env) touches Mitsuba. Per frame it writes vertex buffers and the
camera/light transforms through mi.traverse() + params.update(); it never reloads the scene
(load_dict per frame leaks, mitsuba3 #1890). Parameter keys of the pinned version live here.

Camera model: a Mitsuba perspective sensor per view, set up as the ideal pinhole K_render of
world.rig / rig.ideal_view. Mitsuba puts pixel i's centre at i + 0.5, OpenCV at i, so the
principal point offset is ((W/2 - 0.5) - cx) / W (and likewise for y). A frame is one render call: a
`batch` sensor over the two views' sensors fills a (H, 2W) film, left then right, since each call's
tracing of the scene's kernel costs as much as its execution at our sizes. Rays and AOVs use the views'
own sensors (scene.sensors()[0] and [1]), the very objects the batch renders through.
"""

from __future__ import annotations

import cv2 as cv
import numpy as np

from synthsurg.render.cull import faces_in_view
from synthsurg.render.mitsuba_env import import_mitsuba
from synthsurg.render.normals import VertexNormals, aligned
from synthsurg.world.charts import rest_points
from synthsurg.world.rig import IdealView
from synthsurg.world.timeline import FrameState, World
from synthsurg.world.soak import SOAK_TEXELS
from synthsurg.world.texture import GAUZE_DRY, GAUZE_SOAKED, gauze_albedo
from synthsurg.world.tools import GAUZE, PART_METALLIC, PART_RGB, PART_ROUGHNESS

# parameter keys (Mitsuba 3.6-3.9; the release after 3.9 renames mesh buffers)
TISSUE = "tissue"
VERTICES = "{shape}.vertex_positions"
NORMALS = "{shape}.vertex_normals"
SENSOR_TO_WORLD = "{sensor}.to_world"
LIGHT_TO_WORLD = "light.to_world"
# specular roughness (alpha) of the wet film and of dry tissue per organ kind (the bed's: tissue.roughness), before
# the video's gloss divides it; and the relief of its bump map
KIND_ROUGHNESS = {"solid": (0.02, 0.12), "bowel": (0.03, 0.16), "fat": (0.15, 0.40), "fascia": (0.06, 0.25)}
KIND_BUMP_MM = {"solid": 0.05, "bowel": 0.12, "fat": 0.15, "fascia": 0.08}
BLOOD_REFLECTANCE = [0.50, 0.012, 0.015]  # linear RGB: fresh blood under the scope light, sRGB about (188, 28, 32)
SENSORS = ("left", "right")
# direct lighting by emitter sampling alone: the scope's spot light is a delta light, which a BSDF-sampled ray
# never hits, so BSDF samples add nothing to the image but their cost (a second ray and the BSDF's sampling)
FRAME_INTEGRATOR = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
BOTH = "both"  # the batch sensor of the two views
# a part's uv: the bed's planar map, or a chart in the atlas (its own, or for a sheet its solid organ's)
PLANAR, CHARTED = "planar", "charted"
CV_TO_MITSUBA_CAMERA = np.diag([-1.0, -1.0, 1.0, 1.0])  # OpenCV (x right, y down) -> Mitsuba (x left, y up)


def tool_key(i: int) -> str:
    return f"tool_{i}"


def part_key(i: int) -> str:
    """Tissue part i's shape: the bed is `tissue`, the organs lying on it organ_1, organ_2, ..."""
    return TISSUE if i == 0 else f"organ_{i}"


def principal_point_offset(k: np.ndarray, width_px: int, height_px: int) -> tuple[float, float]:
    return ((width_px / 2 - 0.5) - k[0, 2]) / width_px, ((height_px / 2 - 0.5) - k[1, 2]) / height_px


def blood_uv_from_texture_uv(uv_from_xy: np.ndarray, size_mm: float) -> np.ndarray:
    """Mitsuba's to_uv from the mesh's texture uv to the blood map's (u along x and v along y of the rest
    surface, 0 to 1 over the patch): a 2D affine, written as Mitsuba reads it from a 4x4 (the
    translation in the last column)."""
    texture = np.vstack([uv_from_xy, [0, 0, 1]])
    patch = np.array([[1 / size_mm, 0, 0.5], [0, 1 / size_mm, 0.5], [0, 0, 1]])
    a = patch @ np.linalg.inv(texture)
    m = np.eye(4)
    m[:2, :2], m[:2, 3] = a[:2, :2], a[:2, 2]
    return m


class MitsubaRenderer:
    """Renders a World's frames; also casts rays against the very geometry it renders."""

    def __init__(self, world: World, views: tuple[IdealView, IdealView], spp: int, variant: str = "auto",
                 cull: bool = True):
        """cull: build only the tissue faces the video's views can show (render.cull); False: all of them."""
        mi = import_mitsuba(variant)
        self.mi = mi
        self.world = world
        self.spp = spp
        self.width_px, self.height_px = world.rig.width_px, world.rig.height_px
        tissue = world.tissue
        shown = faces_in_view(world, views) if cull else np.ones(len(tissue.faces), bool)
        # the shapes are made where they are in frame 0, where a video starts: its first update moves nothing, so
        # it rebuilds no acceleration structure
        start = world.state(0, blood=False)
        self._uploaded: dict[str, np.ndarray] = {}  # each shape's vertices last uploaded
        # per part built: (its index, the whole mesh's vertices and faces it holds); a part never in view is left out
        self._parts: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._meshes = {}
        self._normals: dict[str, VertexNormals] = {}  # per shape, what computes its normals from its positions
        for i, part in enumerate(tissue.parts):
            faces = part.first_face + np.flatnonzero(shown[part.faces])
            if not len(faces):
                continue
            vertices = np.unique(tissue.faces[faces])
            self._parts.append((i, vertices, faces))
            self._meshes[part_key(i)] = self._mesh(part_key(i), start.tissue_mm[vertices],
                                                   np.searchsorted(vertices, tissue.faces[faces]), tissue.uv[vertices])
        swabs = world.swabs
        for i, tm in enumerate(world.tool_meshes):
            if tm.kind == GAUZE:  # the n swabs side by side in u, as their stains lie in World.gauze_soak's map
                uv = (tm.uv + [swabs.index(i), 0]) / [len(swabs), 1]
            else:  # its part's texel in PART_RGB, or its own texture's coordinates
                uv = np.column_stack([(tm.part + 0.5) / len(PART_RGB), np.full(len(tm.part), 0.5)]) if tm.uv is None \
                    else tm.uv
            self._meshes[tool_key(i)] = self._mesh(tool_key(i), start.tools_mm[i], tm.faces, uv)
        light = world.spec.light
        scene = {"type": "scene", "integrator": FRAME_INTEGRATOR,
                 "light": {"type": "spot", "intensity": {"type": "rgb", "value": light.intensity},
                           "cutoff_angle": light.cutoff_deg, "beam_width": 0.6 * light.cutoff_deg}}
        for name, view in zip(SENSORS, views):  # one by one: load_dict makes equal dicts (a rectified rig's) one object
            scene[name] = mi.load_dict(self._sensor(view.k_render))
        # both views side by side in one film (exactly 2W wide: the batch resizes its children's films to its share)
        scene[BOTH] = mi.load_dict({"type": "batch", **{name: scene[name] for name in SENSORS},
                                    "film": self._film(2 * self.width_px), "sampler": self._sampler()})
        # the blood map over the planar map, and over the atlas of the charted parts (organs and the sheets on solids):
        # per frame, the first as it is, the second remapped from it (self._atlas_maps)
        self._blood = {PLANAR: self._blood_weight(), CHARTED: None}
        self._atlas_maps = None
        if self._blood[PLANAR] is not None and any(c is not None for c in tissue.charted or ()):
            self._blood[CHARTED], self._atlas_maps = self._atlas_blood()
        self._blood_params = {k: mi.traverse(b) for k, b in self._blood.items() if b is not None}
        materials: dict = {}  # parts of one look share one material (its bitmaps loaded once)
        self._map_textures: dict = {}  # id(a part's maps) -> its albedo, roughness and bump textures
        self._wet_dry_bsdfs: dict = {}  # (kind, id(maps)) -> _wet_dry's BSDF
        self._blood_film = None  # blood's glossy film, one for every part (where the world bleeds)
        for i, vertices, _ in self._parts:
            mesh = self._meshes[part_key(i)]
            if self._look(i)[3] is not None:
                mesh.add_attribute("vertex_opacity", 1, mi.Float(tissue.opacity[vertices].astype(np.float32)))
            scene[part_key(i)] = mesh
            mesh.set_bsdf(self._material(i, materials))

        def per_part(values) -> dict:  # one texel per part (the tool's uv picks its part's)
            img = np.array([values], np.float32)
            return {"type": "bitmap", "bitmap": mi.Bitmap(img if img.ndim == 3 else img[..., None]), "raw": True,
                    "filter_type": "nearest"}

        self._soak_params = None  # the swabs' stain map, updated per frame where the world bleeds
        tool_bsdfs = {}  # one instance per look, shared by the tools: each instance costs every render call's trace
        for i, tm in enumerate(world.tool_meshes):
            look = "gauze" if tm.kind == GAUZE else "instrument"
            if look not in tool_bsdfs:
                if look == "gauze":
                    bsdf = self._gauze_bsdf(len(swabs))
                else:
                    # steel, black insulation and plastic, per part: rough enough that the scope light alone shows
                    # the shape, the shaft smooth enough for a specular line along it; darker than tissue, since
                    # it comes 3-10x closer to the light
                    bsdf = {"type": "principled", "base_color": per_part(PART_RGB),
                            "roughness": per_part(PART_ROUGHNESS), "metallic": per_part(PART_METALLIC),
                            "specular": 0.5}
                tool_bsdfs[look] = mi.load_dict(bsdf)
            self._meshes[tool_key(i)].set_bsdf(tool_bsdfs[look])
            scene[tool_key(i)] = self._meshes[tool_key(i)]
        self.scene = mi.load_dict(scene)
        self.params = mi.traverse(self.scene)
        self._both = [s.id() for s in self.scene.sensors()].index(BOTH)
        # each shape's registry id, as a hit's shape pointer reads as an integer (0: no shape)
        self._part_ids = [self._registry_id(part_key(i)) for i, _, _ in self._parts]
        self._tool_ids = [self._registry_id(tool_key(i)) for i in range(len(world.tool_meshes))]
        self.aov = mi.load_dict({"type": "aov", "aovs": "pos:position,shape:shape_index"})
        self._blood_last = np.zeros((0, 0))  # the blood map last uploaded
        self._soak = np.zeros((0, 0))  # and the stain map

    def _look(self, i: int, planar: bool = False) -> tuple:
        """Part i's material key (kind, id of its maps, map, under): its kind and textures; whether its uv is the
        bed's planar map or a chart's in the atlas (PLANAR, CHARTED; planar: looked up on the planar map, as a
        translucent sheet there shows it); and where it is translucent the key of the part under it as the sheet's
        uv shows it, else None."""
        tissue = self.world.tissue
        part = tissue.parts[i]
        charted = not planar and tissue.charted is not None and tissue.charted[i] is not None
        own = (part.kind, id(self.world.maps[i]), CHARTED if charted else PLANAR)
        translucent = tissue.opacity is not None and tissue.opacity[part.vertices].min() < 1 and part.under != i
        return own + (self._look(part.under, planar=not charted) if translucent else None,)

    def _material(self, i: int, materials: dict, planar: bool = False):
        """Part i's BSDF, shared through `materials` by look: a translucent part's own look blended with the
        look under it by its per-vertex opacity. (Methods, not closures: a recursive closure is a reference
        cycle, which would keep every video's scene alive until the garbage collector runs.)"""
        key = self._look(i, planar)
        own = key[:3] + (None,)
        if own not in materials:
            materials[own] = self._tissue_bsdf(i, self._blood[key[2]])
        if key not in materials:
            under = self._material(self.world.tissue.parts[i].under, materials, key[2] == PLANAR)  # on the sheet's uv
            materials[key] = self.mi.load_dict({
                "type": "blendbsdf", "bsdf_0": under, "bsdf_1": materials[own],
                "weight": {"type": "mesh_attribute", "name": "vertex_opacity"}})
        return materials[key]

    def _atlas_blood(self):
        """The blood map over the atlas of the charted parts (texel_mm of the world's blood map a texel), and
        the remap that fills it from the world's map each frame: per texel, the world map's texel at the rest
        point there (charts.rest_points; none, where no chart covers it)."""
        mi, blood, tissue = self.mi, self.world.blood, self.world.tissue
        # a sheet's faces first, so that where it lies over its organ the organ's own rest points are kept
        charted = [i for i, c in enumerate(tissue.charted) if c is not None]
        faces = np.concatenate([tissue.faces[tissue.parts[i].faces]
                                for i in sorted(charted, key=lambda i: tissue.charted[i] == i)])
        atlas_mm = tissue.uv / tissue.texture_per_mm
        width_mm, height_mm = atlas_mm[np.unique(faces)].max(axis=0)
        w, h = (max(int(np.ceil(extent / blood.texel_mm)), 2) for extent in (width_mm, height_mm))
        rest = rest_points(atlas_mm, tissue.vertices_mm, faces, blood.texel_mm, (h, w))
        maps = np.nan_to_num((rest + blood.size_mm / 2) / blood.texel_mm - 0.5, nan=-2.0).astype(np.float32)
        scale = 1 / (tissue.texture_per_mm * blood.texel_mm)  # uv -> texels -> this map's 0 to 1
        texture = mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(np.zeros((h, w, 1), np.float32)), "raw": True,
                                "wrap_mode": "clamp",
                                "to_uv": mi.ScalarTransform4f(np.diag([scale / w, scale / h, 1.0, 1.0]))})
        return texture, (maps[..., 0], maps[..., 1])

    def _blood_weight(self):
        """The blood map over the bed's planar map of the rest (x, y) (a texture the materials of every part
        drawn on the planar map share: the bed, fat, sheets over them, and charted parts under a sheet there);
        None without bleeding."""
        mi, blood = self.mi, self.world.blood
        if blood is None:
            return None
        return mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(np.zeros((blood.texels, blood.texels, 1), np.float32)),
                             "raw": True, "wrap_mode": "clamp", "to_uv": mi.ScalarTransform4f(
                                 blood_uv_from_texture_uv(self.world.tissue.uv_from_xy, blood.size_mm))})

    def _gauze_bsdf(self, swabs: int) -> dict:
        """Cotton: diffuse, both faces, woven; where the world bleeds, blended per texel with blood-soaked cotton
        by the swabs' stain map (updated per frame). The weave repeats once over each of the swabs side by side."""
        mi = self.mi

        def cotton(look) -> dict:
            return {"type": "diffuse", "reflectance": {"type": "bitmap", "bitmap": mi.Bitmap(gauze_albedo(look)),
                                                       "raw": False, "to_uv": mi.ScalarTransform4f(
                                                           np.diag([swabs, 1.0, 1.0, 1.0]))}}

        bsdf = cotton(GAUZE_DRY)
        if self.world.blood is not None:
            soak = mi.load_dict({"type": "bitmap", "raw": True, "wrap_mode": "clamp",
                                 "bitmap": mi.Bitmap(np.zeros((SOAK_TEXELS, swabs * SOAK_TEXELS, 1), np.float32))})
            self._soak_params = mi.traverse(soak)
            bsdf = {"type": "blendbsdf", "weight": soak, "bsdf_0": bsdf, "bsdf_1": cotton(GAUZE_SOAKED)}
        return {"type": "twosided", "bsdf": bsdf}

    def _textures(self, part: int, bump_mm: float) -> tuple:
        """Part's albedo, roughness and bump (None without relief) textures, loaded once for both its looks (its
        chart's, and the planar map's under a sheet): each map is large, so a second copy would cost memory."""
        mi, maps = self.mi, self.world.maps[part]

        def grey(img: np.ndarray, scale: float = 1.0):
            img = (img.astype(np.float32) * (scale / 255))[..., None]
            return mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(img), "raw": True})

        if id(maps) not in self._map_textures:
            self._map_textures[id(maps)] = (
                mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(maps.albedo), "filter_type": "bilinear",
                              "raw": False}),
                grey(maps.roughness), grey(maps.bump, bump_mm) if bump_mm else None)
        return self._map_textures[id(maps)]

    def _tissue_bsdf(self, part: int, blood_weight):
        """Wet tissue: a plastic-like BSDF (water's film over a diffuse layer) blended per texel between a
        smooth wet and a rougher dry one by the roughness map, under the bump map's relief; where the
        world bleeds, blended again with glossy blood by the blood map (updated per frame). Each part has
        its own maps and its kind's roughness, divided by the video's gloss."""
        tissue = self._wet_dry(part)
        if blood_weight is None:
            return tissue
        if self._blood_film is None:
            self._blood_film = self.mi.load_dict({
                "type": "roughplastic", "distribution": "ggx", "alpha": 0.04, "int_ior": 1.36, "nonlinear": True,
                "diffuse_reflectance": {"type": "rgb", "value": BLOOD_REFLECTANCE}})
        return self.mi.load_dict({"type": "blendbsdf", "weight": blood_weight, "bsdf_0": tissue,
                                  "bsdf_1": self._blood_film})

    def _wet_dry(self, part: int):
        """Part's wet and dry plastics blended by its roughness map, under its relief: made once for the parts
        of one kind and maps, whichever uv shows them, as each plastic tabulates its rough transmittance when
        made (about 13 ms of CPU)."""
        mi, spec = self.mi, self.world.spec.tissue
        kind = self.world.tissue.parts[part].kind
        key = (kind, id(self.world.maps[part]))
        if key in self._wet_dry_bsdfs:
            return self._wet_dry_bsdfs[key]
        rough = spec.roughness if kind == "bed" else KIND_ROUGHNESS[kind]
        rough = tuple(float(np.clip(r / self.world.gloss, 0.01, 1.0)) for r in rough)
        bump_mm = spec.bump_mm if kind == "bed" else KIND_BUMP_MM[kind]

        # one albedo texture object under both plastics: the kernel then looks it up once per sample, not
        # twice (drjit merges the two identical look-ups)
        albedo, roughness, bump = self._textures(part, bump_mm)

        def plastic(alpha: float) -> dict:
            return {"type": "roughplastic", "distribution": "ggx", "alpha": alpha, "int_ior": 1.38, "nonlinear": True,
                    "diffuse_reflectance": albedo}

        bsdf = {"type": "blendbsdf", "weight": roughness, "bsdf_0": plastic(rough[0]), "bsdf_1": plastic(rough[1])}
        if bump_mm:
            bsdf = {"type": "bumpmap", "arbitrary": bump, "bsdf": bsdf}
        self._wet_dry_bsdfs[key] = mi.load_dict(bsdf)
        return self._wet_dry_bsdfs[key]

    def _mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray | None):
        """A mesh with our own vertex normals (render.normals): Mitsuba's, recomputed whenever the positions
        change without them, depend on thread timing."""
        mi = self.mi
        mesh = mi.Mesh(name, vertex_count=len(vertices), face_count=len(faces), has_vertex_normals=True,
                       has_vertex_texcoords=uv is not None)
        self._normals[name] = VertexNormals(mi, faces, len(vertices))
        p = mi.traverse(mesh)
        self._uploaded[name] = np.ascontiguousarray(vertices, np.float32)
        positions = self._positions(self._uploaded[name])
        p["vertex_positions"] = positions
        p["vertex_normals"] = self._normals[name](positions)
        p["faces"] = mi.UInt32(np.asarray(faces, np.uint32).ravel())
        if uv is not None:
            p["vertex_texcoords"] = mi.Float(np.asarray(uv, np.float32).ravel())
        p.update()
        return mesh

    def _sensor(self, k: np.ndarray) -> dict:
        w, h = self.width_px, self.height_px
        ox, oy = principal_point_offset(k, w, h)
        return {"type": "perspective", "fov_axis": "x", "fov": float(np.degrees(2 * np.arctan(w / (2 * k[0, 0])))),
                "principal_point_offset_x": float(ox), "principal_point_offset_y": float(oy),
                "near_clip": 0.5, "far_clip": 1.0e5, "film": self._film(w), "sampler": self._sampler()}

    def _film(self, width_px: int) -> dict:
        return {"type": "hdrfilm", "width": width_px, "height": self.height_px, "rfilter": {"type": "box"},
                "pixel_format": "rgb"}

    def _sampler(self) -> dict:
        return {"type": "independent", "sample_count": self.spp}

    def _registry_id(self, key: str) -> int:
        import drjit as dr

        return int(dr.reinterpret_array(self.mi.UInt32, self.mi.ShapePtr(self._meshes[key]))[0])

    def _upload(self, key: str, vertices_mm: np.ndarray) -> None:
        """A shape's vertices, only when they changed (a static organ, a parked tool): an unchanged shape
        costs neither the upload nor its part of the acceleration structure's rebuild."""
        v = np.ascontiguousarray(vertices_mm, np.float32)
        last = self._uploaded.get(key)
        if last is not None and np.array_equal(last, v):
            return
        positions = self._positions(v)
        self.params[VERTICES.format(shape=key)] = positions
        self.params[NORMALS.format(shape=key)] = self._normals[key](positions)
        self._uploaded[key] = v

    def _positions(self, vertices_mm: np.ndarray):
        """Flat float32 positions as drjit reads them, from a 64-byte aligned buffer (render.normals)."""
        return self.mi.Float(aligned(np.asarray(vertices_mm, np.float32).ravel()))

    def update(self, state: FrameState) -> None:
        mi, p = self.mi, self.params
        for i, vertices, _ in self._parts:
            self._upload(part_key(i), state.tissue_mm[vertices])
        for i, v in enumerate(state.tools_mm):
            self._upload(tool_key(i), v)
        for name, pose in zip(SENSORS, (state.world_from_left, state.world_from_right)):
            p[SENSOR_TO_WORLD.format(sensor=name)] = mi.Transform4f(pose @ CV_TO_MITSUBA_CAMERA)
        p[LIGHT_TO_WORLD] = mi.Transform4f(state.world_from_light)
        if state.blood is not None and not np.array_equal(state.blood, self._blood_last):
            for k, params in self._blood_params.items():
                img = state.blood if k == PLANAR else cv.remap(state.blood, *self._atlas_maps, cv.INTER_LINEAR,
                                                               borderMode=cv.BORDER_CONSTANT, borderValue=0)
                params["data"] = mi.TensorXf(img[..., None])
                params.update()
            self._blood_last = state.blood
        if state.soak is not None and not np.array_equal(state.soak, self._soak):
            self._soak_params["data"] = mi.TensorXf(state.soak[..., None])
            self._soak_params.update()
            self._soak = state.soak
        p.update()

    def _render_both(self, seed: int):
        """Both views in one render call: the batch sensor's film, the left view then the right side by side."""
        return self.mi.render(self.scene, sensor=self._both, spp=self.spp, seed=seed)

    def _split(self, img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.ascontiguousarray(img[:, :self.width_px]), np.ascontiguousarray(img[:, self.width_px:])

    def render(self, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Linear RGB float32 (H, W, 3) for the left and right ideal views."""
        return self._split(np.array(self._render_both(seed)))

    def render_srgb8(self, seed: int, exposure: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """The same renders tone-mapped to sRGB uint8 (H, W, 3), RGB; clipped as a sensor saturates.

        The sRGB curve runs in drjit on the render's own buffer (fused, on all cores) and only
        bytes come back, which is cheaper than the float image plus a numpy pass. The exposure goes in as an
        opaque value: as a literal, each new auto-exposure value would compile the tone curve's kernel again.
        """
        import drjit as dr

        x = dr.clip(self._render_both(seed) * dr.opaque(self.mi.Float, exposure), 0.0, 1.0)
        srgb = dr.select(x <= 0.0031308, 12.92 * x, 1.055 * dr.power(x, 1 / 2.4) - 0.055)
        return self._split(np.array(self.mi.TensorXu8(srgb * 255 + 0.5)))

    def render_aov(self, view: int | str, spp: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Per-pixel mean world position (H, W, 3) of the ideal view (0, 1, or BOTH: the (H, 2W) film of the
        frames' render call), and what the pixel shows, coded as in first_hits (0 tissue, i + 1 tool i,
        -1 nothing; -2 where its samples saw different shapes)."""
        mi = self.mi
        sensor = self._both if view == BOTH else view
        img = np.array(mi.render(self.scene, sensor=sensor, integrator=self.aov, spp=spp, seed=seed))
        # the AOV holds each shape's registry id (0 on a miss), averaged over the pixel's samples
        raw = img[..., 3]
        codes = np.full(raw.shape, -2, np.int64)
        codes[raw == 0] = -1
        for code, shape in [(0, p) for p in self._part_ids] + [(i + 1, p) for i, p in enumerate(self._tool_ids)]:
            codes[raw == float(shape)] = code
        return img[..., 0:3], codes

    def camera_rays(self, view: int, pixels_cv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rays of the rendered sensor through ideal-view pixel positions given in OpenCV convention."""
        mi = self.mi
        sensor = self.scene.sensors()[view]
        px = np.asarray(pixels_cv, np.float64)
        sample = mi.Point2f((px[:, 0] + 0.5) / self.width_px, (px[:, 1] + 0.5) / self.height_px)
        rays, _ = sensor.sample_ray(0.0, 0.5, sample, mi.Point2f(0.5, 0.5))
        return np.array(rays.o).T.reshape(-1, 3), np.array(rays.d).T.reshape(-1, 3)

    def surface_hits(self, origins: np.ndarray, directions: np.ndarray):
        """First surface along each ray: (distance, inf for none; what, 0 tissue (any part), i + 1 tool i, -1 none;
        triangle index (of world.tissue's faces on tissue), -1 for none; its (u, v), the point being
        (1 - u - v) p0 + u p1 + v p2)."""
        import drjit as dr

        mi = self.mi
        o = np.asarray(origins, np.float64).reshape(-1, 3)
        d = np.asarray(directions, np.float64).reshape(-1, 3)
        if not len(o):  # drjit aborts the process on a trace of no rays
            return np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 2))
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        ray = mi.Ray3f(mi.Point3f(o[:, 0], o[:, 1], o[:, 2]), mi.Vector3f(d[:, 0], d[:, 1], d[:, 2]))
        pi = self.scene.ray_intersect_preliminary(ray)
        dr.eval(pi)  # once: each read below would otherwise trace the rays again
        t = np.array(pi.t, np.float64)
        what = np.full(len(t), -1, np.int64)
        with np.errstate(invalid="ignore"):  # a missed ray's triangle and (u, v) are undefined values, set below
            prim = np.array(pi.prim_index).astype(np.int64)
            uv = np.array(pi.prim_uv, np.float64).T.reshape(-1, 2)
        face = np.full(len(t), -1, np.int64)
        shape = np.array(dr.reinterpret_array(mi.UInt32, pi.shape))  # one read, not a kernel per shape
        for (_, _, faces), part in zip(self._parts, self._part_ids):
            on = shape == part
            what[on] = 0
            face[on] = faces[prim[on]]  # the part's triangle -> the whole tissue mesh's
        for i, tool in enumerate(self._tool_ids):
            on = shape == tool
            what[on] = i + 1
            face[on] = prim[on]
        miss = what < 0
        t[miss] = np.inf
        uv[miss] = 0.0
        return t, what, face, uv

    def first_hits(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the first surface along each ray (inf: none) and what it hit (0 tissue, i + 1 tool i, -1)."""
        return self.surface_hits(origins, directions)[:2]
