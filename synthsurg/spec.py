"""Scene specification: frozen dataclasses, loaded from YAML presets and validated once, here.

Every field has a default; a preset states only what differs. Ranges are [low, high] pairs that
are sampled per video. Units are in the names (_mm, _px, _hz, _s, _deg).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from synthsurg.data import data_dir
from synthsurg.errors import InputError
from synthsurg.format.names import is_name

Range = tuple[float, float]

SCENES_DIR = data_dir("scenes")  # presets and textures are package data (pyproject.toml)
TEXTURES_DIR = data_dir("textures")
MAP_NAMES = ("albedo", "roughness", "bump", "vessels")  # a library texture: textures/NAME_{MAP}.png


def _f(default, lo=None, hi=None, doc=""):
    return field(default=default, metadata={"lo": lo, "hi": hi, "doc": doc})


@dataclass(frozen=True)
class VideoSpec:
    width_px: int = _f(480, 32, 4096, "one view")
    height_px: int = _f(270, 32, 4096, "one view")
    fps_hz: float = _f(25.0, 1, 240, "frame rate")
    n_frames: int = _f(200, 2, 100000, "frames per video")
    spp: int = _f(2, 1, 4096, "samples per pixel")
    stack: str = _f("horizontal", doc="horizontal | vertical")
    crf: int = _f(18, 0, 51, "x264 constant rate factor")
    x264_preset: str = _f("veryfast", doc="x264 speed preset")


@dataclass(frozen=True)
class RigSpec:
    hfov_deg: Range = _f((65.0, 75.0), 20, 120, "horizontal field of view of one view")
    baseline_mm: Range = _f((4.0, 6.0), 0.5, 50, "distance between the two views' optical centres")
    rotation_deg: float = _f(0.5, 0, 5, "max rotation between the views, per axis")
    principal_jitter_px: float = _f(4.0, 0, 100, "largest offset of a view's principal point from the image centre, per axis")
    k1: Range = _f((-0.12, -0.04), -1, 1, "radial distortion, r^2 term (OpenCV k1)")
    k2: Range = _f((0.0, 0.02), -1, 1, "radial distortion, r^4 term (OpenCV k2)")
    rectified: bool = _f(False, doc="exactly rectified rig: same intrinsics, no rotation, no distortion")


@dataclass(frozen=True)
class TissueSpec:
    size_mm: float = _f(200.0, 10, 1000, "side of the tissue patch (the camera should not see its edge)")
    grid: int = _f(180, 8, 1024, "vertices per side")
    dome_mm: Range = _f((4.0, 12.0), 0, 100, "organ-like curvature over the patch")
    bumps: int = _f(7, 0, 100, "Gaussian bumps (or dips) on the patch")
    bump_height_mm: Range = _f((-6.0, 8.0), -50, 50, "height of a bump (below 0: a dip)")
    bump_radius_mm: Range = _f((6.0, 20.0), 0.5, 200, "radius (Gaussian sigma) of a bump")
    folds: int = _f(0, 0, 10, "sets of parallel folds")
    fold_amp_mm: Range = _f((0.3, 1.2), 0, 20, "amplitude of a set of folds")
    fold_period_mm: Range = _f((10.0, 25.0), 1, 200, "spacing of the folds in a set")
    lobes: int = _f(0, 0, 50, "rounded ridges lying over the surface (bowel loops, fat lobes): their steep flanks "
                    "and creases are depth edges, so what a box shows changes as the view moves")
    lobe_radius_mm: Range = _f((5.0, 10.0), 0.5, 100, "half width of a lobe")
    lobe_height_mm: Range = _f((3.0, 8.0), 0, 100, "height of a lobe")
    lobe_length_mm: Range = _f((20.0, 60.0), 0, 500, "length of a lobe's straight part (capsule-shaped ends)")
    lobe_bend_per_mm: Range = _f((-0.02, 0.02), -1, 1, "curvature of a lobe's centre line")
    texture: str = _f("procedural", doc="procedural (drawn per video) | a library texture in textures/ "
                      "(kidney, ...)")
    palette: str = _f("abdomen", doc="colours of a procedural texture: abdomen | kidney | heart | liver | bowel | fat | fascia | peritoneum")
    texture_px: int = _f(1024, 32, 8192, "procedural texture size")
    texture_mm: float = _f(70.0, 1, 10000, "size of one (tiling) texture on the tissue; placed per video at a "
                           "random offset and rotation")
    roughness: Range = _f((0.08, 0.30), 0.01, 1, "specular roughness (alpha) under the wet film, and of dry tissue")
    bump_mm: float = _f(0.08, 0, 10, "relief of the bump map")


@dataclass(frozen=True)
class OrgansSpec:
    """Organs lying on the tissue bed (the abdominal wall and peritoneum), each its own mesh and material:
    their edges are real depth discontinuities and the bed between them lies deeper, darker under the
    scope light. Breathing slides each over the bed by its own amount. All counts 0: the bed alone."""

    solid: int = _f(0, 0, 4, "smooth, glossy solid organs (liver/kidney-like), half-ellipsoids with sparse large vessels")
    solid_radius_mm: Range = _f((25.0, 45.0), 2, 300, "half axes of a solid organ's footprint")
    solid_height_mm: Range = _f((8.0, 16.0), 0.5, 100, "height of a solid organ")
    solid_texture: str = _f("liver", doc="library texture of the solid organs (liver, kidney, heart, ...)")
    bowel: int = _f(0, 0, 12, "bowel loops: bent tubes with haustra-like constrictions")
    bowel_radius_mm: Range = _f((8.0, 13.0), 0.5, 50, "tube radius of a bowel loop")
    bowel_length_mm: Range = _f((50.0, 110.0), 5, 500, "length of a bowel loop")
    haustra_period_mm: Range = _f((7.0, 12.0), 1, 100, "spacing of the folds along a loop")
    fat: int = _f(0, 0, 12, "clusters of fat lobules (yellow, less glossy)")
    fat_lobules: int = _f(9, 1, 40, "lobules per cluster")
    fat_radius_mm: Range = _f((3.0, 6.0), 0.5, 50, "radius of a fat lobule")
    fascia: int = _f(0, 0, 6, "thin whitish sheets of fascia/peritoneum with fine vessels, draped over what lies below")
    fascia_radius_mm: Range = _f((12.0, 25.0), 1, 200, "radius of a fascia sheet")
    fascia_opacity: Range = _f((0.5, 0.9), 0, 1, "a fascia sheet's opacity in its middle (per sheet); below 1 it "
                               "frays out at its rim and what it lies on shows through; 1: opaque to a hard edge")
    spread_mm: float = _f(40.0, 0, 500, "organs are placed within this distance of the patch's middle")
    slide_mm: Range = _f((0.5, 2.5), 0, 50, "each organ's own breathing slide over the bed")
    hue_deg: Range = _f((-11.0, 3.0), -180, 180, "domain randomisation per video: hue shift of every texture")
    saturation: Range = _f((0.85, 1.15), 0, 4, "per video: saturation gain of every texture")
    gloss: Range = _f((1.0, 1.6), 0.1, 10, "per video: divides every specular roughness (higher: glossier)")
    vessel_density: Range = _f((0.5, 1.5), 0, 2, "per video: vessels per area, times each texture's own: taken off or "
                               "painted again (turned and shifted) over patches covering |density - 1| of it")


@dataclass(frozen=True)
class MotionSpec:
    rigid: bool = _f(False, doc="no deformation at all (cadaver)")
    breathing_hz: Range = _f((0.2, 0.3), 0, 5, "breathing rate")
    breathing_mm: Range = _f((1.5, 4.0), 0, 50, "rise and fall of the surface")
    breathing_slide_mm: Range = _f((0.5, 2.0), 0, 50, "the organ sliding sideways with the diaphragm")
    heartbeat_hz: Range = _f((1.0, 1.5), 0, 5, "heart rate")
    heartbeat_mm: Range = _f((0.0, 0.8), 0, 20, "systolic bulge of the surface")
    heartbeat_lateral_mm: Range = _f((0.0, 0.3), 0, 20, "systolic contraction towards the heart's centre (less "
                                     "near it), with a half as large twist")
    push_radius_mm: float = _f(7.0, 0.5, 100, "radius (Gaussian sigma) of the dent a touching tool tip presses")


@dataclass(frozen=True)
class ToolsSpec:
    passes_per_min: Range = _f((4.0, 8.0), 0, 120, "instrument passes over the target per minute of video")
    kind: str = _f("grasper", doc="grasper (Cadiere) | maryland | hook | suction | clip_applier | needle_driver (with a "
                   "needle and thread: event n_o) | probe | mixed (grasper or probe) | instruments (any of the first "
                   "six, drawn per pass)")
    jaw_hz: Range = _f((0.0, 0.0), 0, 20, "jawed instruments open and close their jaws this often while in view")
    gauze: float = _f(0.0, 0, 1, "share of grasper passes that carry a gauze swab, lay it over the target a while "
                      "and lift it off (event g_o)")
    shaft_radius_mm: float = _f(2.5, 0.5, 10, "radius of an instrument's shaft")
    pass_s: Range = _f((2.0, 4.0), 0.2, 1000, "duration of one pass over the field")
    dwell_s: Range = _f((0.0, 0.0), 0, 1000, "tool-tissue interaction: the tip stops beside the target this long "
                        "mid-pass, swaying by a mm or two (a touching tip presses throughout)")
    height_mm: Range = _f((3.0, 12.0), 0, 100, "tip height over the target while passing")
    offset_mm: Range = _f((0.0, 3.0), 0, 200, "closest approach of the tip's path to the target, sideways")
    touch_fraction: float = _f(0.5, 0, 1, "share of passes that touch and push the tissue")
    push_mm: Range = _f((1.0, 2.5), 0, 20, "how deep a touching tip presses below the tissue's surface")
    elevation_deg: Range = _f((15.0, 35.0), 0, 89, "shaft angle over the tissue (trocars sit at the side)")
    sweep_deg: Range = _f((60.0, 120.0), 0, 180, "angle between the shaft (seen from above) and its sweep: 90 "
                          "crosses the target broadside, briefly; 0 trails the shaft along the path, over it")


@dataclass(frozen=True)
class BloodSpec:
    bleeds_per_min: Range = _f((0.0, 0.0), 0, 600, "bleeding sources starting per minute of video (mean of the range)")
    offset_mm: Range = _f((0.0, 10.0), 0, 200, "distance of a source from the target")
    rate_mm2_s: Range = _f((10.0, 40.0), 0.01, 1e5, "growth of a pool's area")
    max_radius_mm: Range = _f((2.0, 6.0), 0.1, 100, "half-width a pool grows to (across its flow)")
    stretch: Range = _f((1.0, 2.5), 1, 10, "length over width of a pool, which runs downhill")
    hold_s: Range = _f((2.0, 6.0), 0, 1000, "how long a grown pool (or a stream, once its last pool has grown) stays "
                       "before it is suctioned away")
    streams_per_min: Range = _f((0.0, 0.0), 0, 600, "streams starting per minute: blood running downhill from a "
                                "source near the target, over the organs' flanks (mean of the range)")
    stream_width_mm: Range = _f((1.0, 2.5), 0.05, 20, "width of a stream")
    stream_length_mm: Range = _f((8.0, 30.0), 0.5, 500, "how far a stream runs downhill (less where the surface levels out)")
    stream_speed_mm_s: Range = _f((3.0, 12.0), 0.01, 1000, "how fast a stream's front runs")
    texel_mm: float = _f(0.25, 0.01, 10, "resolution of the blood map over the tissue patch")


@dataclass(frozen=True)
class CameraSpec:
    path: str = _f("robotic", doc="static | robotic | handheld")
    distance_mm: Range = _f((50.0, 75.0), 5, 1000, "distance from the scope to the point it looks at")
    tilt_deg: Range = _f((0.0, 25.0), 0, 80, "angle of the viewing direction from the tissue's normal")
    move_s: Range = _f((1.5, 3.0), 0.1, 1000, "robotic: duration of one move")
    hold_s: Range = _f((0.5, 2.0), 0, 1000, "robotic: hold between moves")
    move_mm: Range = _f((5.0, 15.0), 0, 200, "robotic: target shift per move")
    zoom_mm: Range = _f((-15.0, 15.0), -200, 200, "robotic: distance change per move")
    turn_deg: float = _f(20.0, 0, 180, "robotic: largest change of the viewing azimuth per move")
    wander_mm: float = _f(20.0, 0, 500, "robotic: the camera's target stays this close to the middle of the tissue")
    tremor_hz: Range = _f((8.0, 12.0), 0, 60, "handheld: frequency of the hand tremor")
    tremor_deg: float = _f(0.12, 0, 10, "handheld: peak-to-peak rotation of the hand tremor (0: none)")
    drift_mm: float = _f(3.0, 0, 100, "handheld: slow drift amplitude")


@dataclass(frozen=True)
class LightSpec:
    intensity: float = _f(1.2e4, 0, 1e9, "spot light at the scope tip, radiant intensity")
    cutoff_deg: float = _f(55.0, 1, 89, "half angle of the spot light's cone")
    exposure: float = _f(1.0, 0.01, 100, "gain on the rendered radiance before the camera's tone curve")


@dataclass(frozen=True)
class OpticsSpec:
    """Endoscope image formation after the render; every effect is off at its zero value."""

    vignetting: float = _f(0.0, 0, 1, "darkening at the image corners (0: none, 1: black corners)")
    noise_levels: float = _f(0.0, 0, 50, "sensor noise std at mid grey, in 8-bit levels (shot + read noise)")
    auto_exposure: bool = _f(False, doc="exposure follows the image brightness, as an endoscope camera's AE")
    exposure_target: float = _f(0.35, 0.01, 1, "AE: mean sRGB brightness it steers to")
    exposure_speed: float = _f(0.3, 0, 1, "AE: share of the error corrected per frame")
    smoke: float = _f(0.0, 0, 1, "density of a drifting haze (electrocautery smoke)")
    interlace: bool = _f(False, doc="odd rows from the previous frame, as an interlaced camera shows motion")
    motion_blur_px: float = _f(0.0, 0, 1000, "image motion per frame (every drawn keypoint, tool tips) above which the "
                               "frame is averaged over sub-frames of its exposure; 0: off")
    motion_blur_subframes: int = _f(4, 2, 32, "sub-frames per blurred frame")
    shutter: float = _f(0.5, 0.01, 1, "exposure as a share of the frame period")


@dataclass(frozen=True)
class TruthSpec:
    sphere_radius_mm: float = _f(2.5, 0.1, 50, "SurgT's labelling sphere")
    anchor_spacing_frames: int = _f(50, 1, 100000, "frames between a keypoint's anchors (where SurgT restarts a tracker)")
    occlusion_tolerance_mm: float = _f(0.05, 0, 10, "a hit this much before the point does not occlude it")
    difficult_motion_px: float = _f(12.0, 0, 1e6, "image motion per frame (rectified left) above which a human can't label")
    difficult_hidden_fraction: float = _f(0.5, 0, 1, "share of the sphere's surface patch hidden (by tools or tissue)")
    difficult_highlight_deg: float = _f(2.0, 0, 90, "normal within this angle of the mirror direction to the scope: saturated highlight")
    difficult_smoke: float = _f(0.15, 0, 1, "smoke haze in front of the keypoint (share of its light replaced) above "
                                "which it is difficult")
    span_gap_frames: int = _f(0, 0, 1000, "labelled gaps of at most this many frames between unlabelled ones become "
                              "difficult (reason span): annotators mark spans; 0: per-frame truth")
    difficult_blood: float = _f(0.5, 0, 1, "blood coverage over the keypoint above which it is difficult (its texture "
                                "is hidden)")
    draw_candidates: int = _f(1, 1, 20, "keypoints drawn in frame 0 per one kept: the video labels them all and keeps, "
                              "of those that can be scored, the ones clear in the most frames, as an annotator "
                              "picks points they can follow")
    min_scored_fraction: float = _f(0.5, 0, 1, "every keypoint has an anchor followed by a clear frame at least this "
                                    "share of the video later (else the keypoint, then the smoke, is redrawn), so every "
                                    "video can be scored")


@dataclass(frozen=True)
class SceneSpec:
    name: str = _f("default", doc="the preset's name (a preset file: its file name)")
    video: VideoSpec = field(default_factory=VideoSpec)
    rig: RigSpec = field(default_factory=RigSpec)
    tissue: TissueSpec = field(default_factory=TissueSpec)
    organs: OrgansSpec = field(default_factory=OrgansSpec)
    motion: MotionSpec = field(default_factory=MotionSpec)
    tools: ToolsSpec = field(default_factory=ToolsSpec)
    blood: BloodSpec = field(default_factory=BloodSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    light: LightSpec = field(default_factory=LightSpec)
    optics: OpticsSpec = field(default_factory=OpticsSpec)
    truth: TruthSpec = field(default_factory=TruthSpec)


_CHOICES = {("video", "stack"): ("horizontal", "vertical"),
            ("video", "x264_preset"): ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow"), ("tools", "kind"): ("grasper", "maryland", "hook", "suction", "clip_applier", "needle_driver", "probe", "mixed",
                                 "instruments"),
            ("tissue", "palette"): ("abdomen", "kidney", "heart", "liver", "bowel", "fat", "fascia", "peritoneum"),
            ("camera", "path"): ("static", "robotic", "handheld")}


def _build(cls, raw: Any, where: str, source: str):
    if not isinstance(raw, dict):
        raise InputError(f"{source}: {where.rstrip('.') or 'top level'} must be a mapping")
    hints = typing.get_type_hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - set(names), key=str)
    if unknown:
        raise InputError(f"{source}: unknown key {where}{unknown[0]} (known: {', '.join(names)})")
    kw = {}
    for name, value in raw.items():
        key = f"{where}{name}"
        f, hint = names[name], hints[name]
        if dataclasses.is_dataclass(hint):
            kw[name] = _build(hint, value, f"{key}.", source)
            continue
        kw[name] = _convert(hint, value, key, source)
        lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
        for v in (kw[name] if isinstance(kw[name], tuple) else (kw[name],)):
            if isinstance(v, (int, float)) and not isinstance(v, bool) and (
                    (lo is not None and v < lo) or (hi is not None and v > hi)):
                raise InputError(f"{source}: {key} = {value!r} is out of range [{lo}, {hi}]")
        choice = _CHOICES.get(tuple(key.split(".")))
        if choice and kw[name] not in choice:
            raise InputError(f"{source}: {key} must be one of {', '.join(choice)}, got {value!r}")
    return cls(**kw)


def _finite(v, key: str, value, source: str) -> float:
    """float(v), refusing bools, NaN (which passes every range check) and infinity."""
    if isinstance(v, bool):
        raise TypeError
    x = float(v)
    if not math.isfinite(x):
        raise InputError(f"{source}: {key} = {value!r} is not finite")
    return x


def _convert(hint, value, key: str, source: str):
    try:
        if hint is bool:
            if not isinstance(value, bool):
                raise TypeError
            return value
        if hint is int:
            if _finite(value, key, value, source) != int(value):
                raise TypeError
            return int(value)
        if hint is float:
            return _finite(value, key, value, source)
        if hint is str:
            if not isinstance(value, str):
                raise TypeError
            return value
        if typing.get_origin(hint) is tuple:  # a [low, high] range; a single number means a fixed value
            vals = [value, value] if isinstance(value, (int, float)) and not isinstance(value, bool) else list(value)
            if len(vals) != 2:
                raise TypeError
            lo, hi = (_finite(v, key, value, source) for v in vals)
            if lo > hi:
                raise InputError(f"{source}: {key} = {value!r}: low > high")
            return (lo, hi)
    except (TypeError, ValueError, OverflowError):
        pass
    else:
        raise AssertionError(f"unsupported spec type {hint}")
    raise InputError(f"{source}: {key} = {value!r} is not a valid {getattr(hint, '__name__', 'range [low, high]')}")


def spec_from_dict(raw: dict, source: str = "spec") -> SceneSpec:
    spec = _build(SceneSpec, raw, "", source)
    for key, texture in (("tissue.texture", spec.tissue.texture), ("organs.solid_texture", spec.organs.solid_texture)):
        if (texture != "procedural" or key != "tissue.texture") and not (
                is_name(texture) and all((TEXTURES_DIR / f"{texture}_{m}.png").is_file() for m in MAP_NAMES)):
            known = sorted(p.name.rsplit("_", 1)[0] for p in TEXTURES_DIR.glob("*_albedo.png"))
            raise InputError(f"{source}: {key} = {texture!r}: not in {TEXTURES_DIR} (procedural, {', '.join(known)})")
    v = spec.video
    if v.width_px % 2 or v.height_px % 2:
        raise InputError(f"{source}: video.width_px and video.height_px must be even for H.264 (yuv420p), "
                         f"got {v.width_px}x{v.height_px}")
    return spec


def preset_path(name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SCENES_DIR / f"{name_or_path}.yaml"


def load_preset(name_or_path: str, overrides: dict[str, Any] | None = None) -> SceneSpec:
    """Preset YAML (safe-loaded) + dotted overrides such as {"video.width_px": 160} -> validated spec."""
    path = preset_path(name_or_path)
    if not path.is_file():
        known = sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))
        raise InputError(f"{path}: preset not found (presets: {', '.join(known)})")
    raw = _load_yaml(path)
    if not isinstance(raw, dict):
        raise InputError(f"{path}: a preset must be a mapping, got {type(raw).__name__}")
    raw.setdefault("name", path.stem)
    for dotted, value in (overrides or {}).items():
        node = raw
        *parents, leaf = dotted.split(".")
        for i, p in enumerate(parents):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise InputError(f"{path}: {'.'.join(parents[:i + 1])} must be a mapping, got {node!r:.60}")
        node[leaf] = value
    return spec_from_dict(raw, str(path))


def _load_yaml(path: Path) -> Any:
    """A preset file, safe-loaded; unreadable, empty or garbled: an InputError naming it."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({type(e).__name__})") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise InputError(f"{path}: garbled YAML{f' at line {mark.line + 1}' if mark is not None else ''}") from None
    except RecursionError:
        raise InputError(f"{path}: garbled YAML (nested too deeply)") from None
    if raw is None:  # nothing, or only comments: a mistake (a preset that changes nothing says `{}`)
        raise InputError(f"{path}: file is empty")
    return raw


@dataclass(frozen=True)
class Plan:
    """What each case of a dataset is rendered with: one spec, or a mix of presets drawn per case."""

    name: str
    choices: tuple[SceneSpec, ...]
    pinned: tuple[tuple[int, SceneSpec], ...] = ()  # (case index, its spec): cases not drawn

    def spec_for_case(self, seed: int, case_index: int) -> SceneSpec:
        for index, spec in self.pinned:
            if index == case_index:
                return spec
        if len(self.choices) == 1:
            return self.choices[0]
        from synthsurg.rng import child_rng

        return self.choices[int(child_rng(seed, "case", case_index, "preset").integers(len(self.choices)))]


def _flatten(raw: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in raw.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def load_plan(name_or_path: str, overrides: dict[str, Any] | None = None) -> Plan:
    """A preset, or a mix preset: `mix: [names]`, optional `max_width_px` (each preset is scaled down
    from its native resolution to at most this width), optional `cases: {C: name}` (case_C is rendered with
    that preset, not drawn; the other cases' draws are unchanged), and spec keys applied to every preset."""
    path = preset_path(name_or_path)
    if not path.is_file():
        load_preset(name_or_path)  # raises the not-found error
    raw = _load_yaml(path)
    if not isinstance(raw, dict) or "mix" not in raw:
        return Plan(path.stem, (load_preset(name_or_path, overrides),))
    names = raw.pop("mix")
    pins = raw.pop("cases", {})
    if not isinstance(pins, dict) or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 1
                                             and isinstance(n, str) and n for c, n in pins.items()):
        raise InputError(f"{path}: cases must map case numbers (1, 2, ...) to preset names, got {pins!r:.60}")
    max_w = None
    if "max_width_px" in raw:
        max_w = _convert(int, raw.pop("max_width_px"), "max_width_px", str(path))
        if max_w < 32:
            raise InputError(f"{path}: max_width_px = {max_w} is out of range [32, 4096]")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise InputError(f"{path}: mix must be a list of preset names, got {names!r:.60}")
    _build(SceneSpec, raw, "", str(path))  # the keys shared by every preset, checked here to name this file
    for where, name in [*((f"mix[{i}]", n) for i, n in enumerate(names)), *((f"cases[{c}]", n) for c, n in pins.items())]:
        if Path(name).suffix not in (".yaml", ".yml") and not is_name(name):
            raise InputError(f"{path}: {where} {name!r:.80} is not a preset name (or a .yaml path)")
        if not preset_path(name).is_file():
            known = sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))
            raise InputError(f"{path}: {where} {name!r:.80}: preset not found (presets: {', '.join(known)})")
    shared = _flatten(raw)

    def scaled(name: str) -> SceneSpec:
        native = load_preset(name, shared)
        extra = dict(shared)
        if max_w is not None and native.video.width_px > max_w:
            scale = max_w / native.video.width_px
            extra["video.width_px"] = int(round(native.video.width_px * scale / 2)) * 2
            extra["video.height_px"] = int(round(native.video.height_px * scale / 2)) * 2
        extra.update(overrides or {})
        return load_preset(name, extra)

    return Plan(path.stem, tuple(scaled(n) for n in names), tuple((c - 1, scaled(n)) for c, n in sorted(pins.items())))


def spec_fields(cls=SceneSpec, prefix: str = "") -> dict[str, tuple[Any, dataclasses.Field]]:
    """Every settable key of a spec, dotted ("tools.passes_per_min"), with its type hint and field."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out.update(spec_fields(hints[f.name], f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = (hints[f.name], f)
    return out


def parse_override(text: str) -> tuple[str, Any]:
    """One `--set KEY=VALUE`: a dotted spec key and its value read as YAML (0, 2.5, true, [1, 3], vertical),
    validated as the same key in a preset is (type, range, choices)."""
    key, sep, value_text = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InputError(f"--set {text!r}: expected KEY=VALUE, e.g. tools.passes_per_min=0")
    known = spec_fields()
    if key not in known:
        close = difflib.get_close_matches(key, known, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(f"--set {key}: unknown spec key{hint}; docs/spec.md lists every key")
    try:
        value = yaml.safe_load(value_text)
    except yaml.YAMLError:
        raise InputError(f"--set {key}: {value_text!r} is not a YAML value") from None
    raw: dict = {}
    *parents, leaf = key.split(".")
    node = raw
    for name in parents:
        node = node.setdefault(name, {})
    node[leaf] = value
    spec_from_dict(raw, "--set")
    return key, value


def preset_names() -> list[str]:
    return sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))


def preset_summary(name: str) -> tuple[str, str]:
    """A preset's native size (or what it mixes) and the first sentence of its leading comment."""
    path = preset_path(name)
    text = path.read_text(encoding="utf-8")
    head = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        head.append(line.lstrip("#").strip())
    found = re.match(r"(.+?\.)(\s+[A-Z]|$)", " ".join(head))  # "e.g. this" goes on
    about = found.group(1) if found else " ".join(head)
    raw = _load_yaml(path)
    if isinstance(raw, dict) and "mix" in raw:
        width = f", <= {raw['max_width_px']} px wide" if "max_width_px" in raw else ""
        return f"mix of {len(raw['mix'])}{width}", about
    v = load_preset(name).video
    return f"{v.width_px}x{v.height_px} at {v.fps_hz:g} Hz", about


def spec_to_dict(spec: SceneSpec) -> dict:
    def plain(x):
        if isinstance(x, tuple):
            return [plain(v) for v in x]
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        return x
    return plain(dataclasses.asdict(spec))
