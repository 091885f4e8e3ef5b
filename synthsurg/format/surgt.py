"""SurgT dataset format: read and write info.yaml, calibration.yaml, gt_rectified_K.yaml, config.yaml.

Layout of one video folder (as the SurgT benchmarking tool reads it):
  info.yaml          video_stack (horizontal|vertical), resolution {width, height} of ONE view,
                     name_video, name_ground_truth (list of gt file names, one per keypoint)
  calibration.yaml   OpenCV FileStorage: M1 D1 M2 D2 R T (T in mm, left->right), each stored as
                     a row matrix where the reference reads `.mat()[0]` (T, D1, D2)
  gt_rectified_K.yaml  frame index -> [is_visible_in_both_stereo, is_difficult,
                     [[u, v, w, h] left, [u, v, w, h] right] or null], rectified pixels
  video.mp4          both views stacked in one frame

We write plain YAML (yaml.safe_load reads it); we read the reference's files too, whose gt files
are `yaml.dump`s of Python tuples (`!!python/tuple`), with a safe loader that maps tuples to lists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from synthsurg.errors import InputError
from synthsurg.files import replacing
from synthsurg.format.names import checked_name, is_inside, is_relative

Box = tuple[float, float, float, float]  # (u, v, width, height), rectified pixels, top-left origin

STACKS = ("horizontal", "vertical")


class _TupleSafeLoader(yaml.SafeLoader):
    """SafeLoader that also reads `!!python/tuple` (as lists): no arbitrary objects."""


_TupleSafeLoader.add_constructor(
    "tag:yaml.org,2002:python/tuple",
    lambda loader, node: loader.construct_sequence(node, deep=True),
)


def load_yaml(path: Path) -> Any:
    """Read a YAML file safely; a missing, empty or garbled file is an InputError naming it."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from e
    try:
        data = yaml.load(text, Loader=_TupleSafeLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{path}: garbled YAML{where}") from e
    except RecursionError:
        raise InputError(f"{path}: garbled YAML (nested too deeply)") from None
    if data is None:
        raise InputError(f"{path}: file is empty")
    return data


def dump_yaml(data: Any) -> str:
    """Plain, deterministic YAML (keys in insertion order)."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120)


# ---------------------------------------------------------------------------------------------
# info.yaml


@dataclass(frozen=True)
class VideoInfo:
    video_stack: str
    width_px: int  # of one view
    height_px: int
    name_video: str
    name_ground_truth: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.video_stack not in STACKS:
            raise InputError(f"video_stack must be one of {STACKS}, got {self.video_stack!r}")


def _integer(value: Any, where: str) -> int:
    """An integer field: an int (not a bool) or an integral float; else an InputError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
            isinstance(value, float) and not value.is_integer()):
        raise InputError(f"{where} must be an integer, got {value!r:.80}")
    return int(value)


def read_info(path: Path) -> VideoInfo:
    path = Path(path)
    d = load_yaml(path)
    if not isinstance(d, dict):
        raise InputError(f"{path}: expected a mapping (video_stack, resolution, name_video, name_ground_truth), "
                         f"got {type(d).__name__}")
    missing = [k for k in ("video_stack", "resolution", "name_video", "name_ground_truth") if k not in d]
    if missing:
        raise InputError(f"{path}: missing field {missing[0]}")
    res = d["resolution"]
    if not isinstance(res, dict) or "width" not in res or "height" not in res:
        raise InputError(f"{path}: resolution must be a mapping {{width, height}}, got {res!r:.80}")
    width = _integer(res["width"], f"{path}: resolution.width")
    height = _integer(res["height"], f"{path}: resolution.height")
    if width <= 0 or height <= 0:
        raise InputError(f"{path}: resolution must be positive, got {width}x{height}")
    if d["video_stack"] not in STACKS:
        raise InputError(f"{path}: video_stack must be one of {STACKS}, got {d['video_stack']!r:.80}")
    name_video = checked_name(d["name_video"], path, "name_video", "a file name inside the video folder")
    gts = d["name_ground_truth"]
    if isinstance(gts, str):
        gts = [gts]
    if not isinstance(gts, list):
        raise InputError(f"{path}: name_ground_truth must be a list of file names, got {gts!r:.80}")
    if not gts:
        raise InputError(f"{path}: name_ground_truth is empty")
    for i, g in enumerate(gts):
        checked_name(g, path, f"name_ground_truth[{i}]", "a file name inside the video folder")
    return VideoInfo(video_stack=d["video_stack"], width_px=width, height_px=height, name_video=name_video,
                     name_ground_truth=tuple(gts))


def info_to_yaml(info: VideoInfo) -> str:
    return dump_yaml({
        "video_stack": info.video_stack,
        "resolution": {"width": info.width_px, "height": info.height_px},
        "name_video": info.name_video,
        "name_ground_truth": list(info.name_ground_truth),
    })


# ---------------------------------------------------------------------------------------------
# calibration.yaml


@dataclass(frozen=True, eq=False)
class Calibration:
    """Stereo calibration as SurgT stores it. T (mm) and R take left-camera points to the right camera."""

    m1: np.ndarray  # 3x3 left intrinsics (OpenCV convention: pixel i's centre at i)
    d1: np.ndarray  # distortion coefficients, 1-D
    m2: np.ndarray
    d2: np.ndarray
    r: np.ndarray  # 3x3
    t: np.ndarray  # 3, mm


_CALIB_FIELDS = ("M1", "D1", "M2", "D2", "R", "T")
_DISTORTION_SIZES = (4, 5, 8, 12, 14)  # what OpenCV's distortion models take


def read_calibration(path: Path) -> Calibration:
    import cv2 as cv

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty")
    try:
        fs = cv.FileStorage(str(path), cv.FILE_STORAGE_READ)
    except (cv.error, SystemError) as e:  # OpenCV's parser error surfaces as either
        raise InputError(f"{path}: garbled OpenCV FileStorage file") from e
    try:
        if not fs.isOpened():
            raise InputError(f"{path}: not an OpenCV FileStorage file")
        mats = {}
        for name in _CALIB_FIELDS:
            try:
                node = fs.getNode(name)
            except (cv.error, SystemError):  # the top level is not a mapping
                raise InputError(f"{path}: expected a mapping of matrices ({', '.join(_CALIB_FIELDS)})") from None
            if node.empty() or node.isNone():
                raise InputError(f"{path}: missing matrix {name}")
            try:
                m = node.mat() if node.isMap() else None
            except (cv.error, SystemError):  # a mapping that is not an !!opencv-matrix
                m = None
            if m is None:
                raise InputError(f"{path}: {name} is not an OpenCV matrix (!!opencv-matrix rows, cols, dt, data)")
            try:
                mats[name] = np.asarray(m, dtype=np.float64)
            except (TypeError, ValueError):
                raise InputError(f"{path}: {name} is not a numeric matrix") from None
    finally:
        fs.release()
    shapes = {"M1": (3, 3), "M2": (3, 3), "R": (3, 3)}
    for name, shape in shapes.items():
        if mats[name].shape != shape:
            raise InputError(f"{path}: {name} must be 3x3, got {mats[name].shape}")
    if mats["T"].size != 3:
        raise InputError(f"{path}: T must have 3 elements, got {mats['T'].size}")
    for name in ("D1", "D2"):
        if mats[name].size not in _DISTORTION_SIZES:
            raise InputError(f"{path}: {name} must have 4, 5, 8, 12 or 14 coefficients (OpenCV), "
                             f"got {mats[name].size}")
    for name, m in mats.items():
        if not np.all(np.isfinite(m)):
            raise InputError(f"{path}: {name} has non-finite values")
    return Calibration(
        m1=mats["M1"], d1=mats["D1"].ravel(), m2=mats["M2"], d2=mats["D2"].ravel(),
        r=mats["R"], t=mats["T"].ravel(),
    )


def write_calibration(path: Path, calib: Calibration) -> None:
    """OpenCV FileStorage YAML; T, D1, D2 as row matrices (the reference reads `.mat()[0]`)."""
    import cv2 as cv

    with replacing(Path(path), suffix=".yaml") as tmp:  # FileStorage picks the format by the suffix
        fs = cv.FileStorage(str(tmp), cv.FILE_STORAGE_WRITE)
        fs.write("R", np.asarray(calib.r, np.float64).reshape(3, 3))
        fs.write("T", np.asarray(calib.t, np.float64).reshape(1, 3))
        fs.write("M1", np.asarray(calib.m1, np.float64).reshape(3, 3))
        fs.write("D1", np.asarray(calib.d1, np.float64).reshape(1, -1))
        fs.write("M2", np.asarray(calib.m2, np.float64).reshape(3, 3))
        fs.write("D2", np.asarray(calib.d2, np.float64).reshape(1, -1))
        fs.release()


# ---------------------------------------------------------------------------------------------
# gt_rectified_K.yaml


@dataclass(frozen=True)
class GTFrame:
    visible: bool  # is_visible_in_both_stereo
    difficult: bool  # is_difficult
    box_left: Box | None
    box_right: Box | None


def _parse_box(raw: Any, where: str) -> Box:
    if not isinstance(raw, (list, tuple)) or len(raw) != 4:
        raise InputError(f"{where}: a box must be [u, v, w, h], got {raw!r:.80}")
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in raw):
        raise InputError(f"{where}: box has a non-number: {raw!r:.80}")
    box = tuple(float(x) for x in raw)
    if not all(math.isfinite(x) for x in box):
        raise InputError(f"{where}: box has NaN or infinite values: {raw!r}")
    if box[2] <= 0 or box[3] <= 0:
        raise InputError(f"{where}: box width and height must be positive, got {raw!r}")
    # keep the reference's integer boxes integers (OpenCV trackers refuse float boxes)
    if all(isinstance(x, int) and not isinstance(x, bool) for x in raw):
        return tuple(int(x) for x in raw)  # type: ignore[return-value]
    return box  # type: ignore[return-value]


def parse_gt(data: Any, path: Path) -> list[GTFrame]:
    """Validate a loaded gt file: frames 0..n-1, each [visible, difficult, boxes-or-null]."""
    if not isinstance(data, dict) or not data:
        raise InputError(f"{path}: expected a mapping frame -> [visible, difficult, boxes]")
    by_index = {}
    for k, v in data.items():
        if isinstance(k, str) and k.strip().lstrip("+-").isdigit():
            i = int(k)
        elif isinstance(k, int) and not isinstance(k, bool):
            i = k
        else:
            raise InputError(f"{path}: frame indices must be integers, got {k!r:.40}")
        if i in by_index:
            raise InputError(f"{path}: frame {i} is given twice")
        by_index[i] = v
    keys = sorted(by_index)
    if keys != list(range(len(keys))):
        if keys[0] < 0:
            raise InputError(f"{path}: frames must be 0..{len(keys) - 1} without gaps; got frame {keys[0]}")
        missing = next(i for i, k in enumerate(keys) if k != i)  # keys are sorted, distinct and >= 0
        raise InputError(f"{path}: frames must be 0..{len(keys) - 1} without gaps; missing frame {[missing]}")
    frames = []
    for i in keys:
        raw = by_index[i]
        where = f"{path}: frame {i}"
        if not isinstance(raw, (list, tuple)) or len(raw) != 3:
            raise InputError(f"{where}: expected [visible, difficult, boxes], got {raw!r:.80}")
        vis, diff, boxes = raw
        if not isinstance(vis, bool) or not isinstance(diff, bool):
            raise InputError(f"{where}: visible and difficult must be true/false, got {vis!r:.30}, {diff!r:.30}")
        if boxes is None:
            if vis and not diff:
                raise InputError(f"{where}: visible, not difficult, but no boxes")
            frames.append(GTFrame(vis, diff, None, None))
            continue
        if not isinstance(boxes, (list, tuple)) or len(boxes) != 2:
            raise InputError(f"{where}: expected [left box, right box], got {boxes!r:.80}")
        frames.append(GTFrame(vis, diff, _parse_box(boxes[0], where), _parse_box(boxes[1], where)))
    return frames


def read_gt(path: Path) -> list[GTFrame]:
    return parse_gt(load_yaml(path), Path(path))


def _box_text(box: Box) -> str:
    return "[" + ", ".join(str(int(x)) if float(x).is_integer() else repr(float(x)) for x in box) + "]"


def gt_to_yaml(frames: list[GTFrame]) -> str:
    """One line per frame: `i: [true, false, [[u, v, w, h], [u, v, w, h]]]` (plain YAML)."""
    lines = []
    for i, f in enumerate(frames):
        vis = "true" if f.visible else "false"
        diff = "true" if f.difficult else "false"
        if f.box_left is None or f.box_right is None:
            boxes = "null"
        else:
            boxes = f"[{_box_text(f.box_left)}, {_box_text(f.box_right)}]"
        lines.append(f"{i}: [{vis}, {diff}, {boxes}]")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# config.yaml (dataset level, laid out like the benchmarking tool's)


@dataclass(frozen=True)
class ResultsConfig:
    n_misses_allowed: int = 10
    iou_threshold: float = 0.1
    err_3d_threshold_mm: float = 100.0


@dataclass(frozen=True)
class VideoEntry:
    case: str
    video: str
    path: Path
    anchors: tuple[tuple[int, ...], ...]  # one tuple of anchor frames per keypoint


@dataclass(frozen=True)
class Subset:
    name: str
    n_min: int
    n_max: int
    is_to_evaluate: bool
    videos: tuple[VideoEntry, ...]

    def cases(self) -> list[str]:
        return list(dict.fromkeys(v.case for v in self.videos))


@dataclass(frozen=True)
class DatasetConfig:
    path: Path
    is_to_rectify: bool
    results: ResultsConfig
    subsets: tuple[Subset, ...] = field(default_factory=tuple)

    def selected(self, subset: str | None = None) -> list[Subset]:
        """The subsets a tool scores or exports: the one named `subset`, else every one with is_to_evaluate."""
        chosen = [s for s in self.subsets if (s.name == subset if subset else s.is_to_evaluate)]
        if subset and not chosen:
            raise InputError(f"{self.path}: no subset {subset!r}")
        return chosen


SUBSETS = ("validation", "test")


def _resolve_data_root(config_path: Path, dir_value: str, subdir: str, probe: str | None = None) -> Path:
    """Where `dir` points: a relative one against the config's folder (then the CWD, as the reference
    resolves it); an absolute one as it is, unless the config's own folder holds `subdir` (and in it the
    folder `probe`, the subset's first case, so that a `subdir` such as "." does not always match).

    Our writer stores an absolute `dir` so that the reference tool, which resolves it against its own
    working directory, finds the data; a dataset copied or moved with its config.yaml is then found
    beside the config, not at the place it was written.
    """
    d = Path(dir_value)
    here = config_path.parent
    candidates = [here / d, Path.cwd() / d] if not d.is_absolute() else [here, d]
    for c in candidates:
        if (c / subdir / (probe or "")).is_dir():
            return c
    return candidates[0] if not d.is_absolute() else d


def _placeholder(value: Any) -> bool:
    """The reference's config marks hidden (not yet published) data with None, which YAML reads as the
    string 'None' (e.g. `N_min: None`, `cases: {case_1: None}`), or null."""
    return value is None or value == "None"


def _id(key: Any, path: Path, where: str, what: str) -> str:
    """A case or video id (a mapping key: a string, or an integer such as the reference's video `1`),
    as a single path component."""
    if isinstance(key, bool) or not isinstance(key, (str, int)):
        raise InputError(f"{path}: {where} {key!r:.80} is not {what}")
    return checked_name(str(key), path, where, what)


def _lookup(mapping: dict, key: Any) -> Any:
    """mapping[key], also when one side writes the video id `1` as an integer and the other as '1'."""
    if key in mapping:
        return mapping[key]
    for k, v in mapping.items():
        if not isinstance(k, bool) and str(k) == str(key):
            return v
    raise KeyError(key)


def read_config(path: Path) -> DatasetConfig:
    path = Path(path)
    d = load_yaml(path)
    if not isinstance(d, dict):
        raise InputError(f"{path}: expected a mapping at the top level, got {type(d).__name__}")

    def mapping(value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise InputError(f"{path}: {where} must be a mapping, got {value!r:.60}")
        return value

    def need(m: dict, key: str, where: str) -> Any:
        if key not in m:
            raise InputError(f"{path}: missing field {where}{key}")
        return m[key]

    def number(value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"{path}: {where} must be a finite number, got {value!r:.60}")
        return float(value)

    def integer(value: Any, where: str) -> int:
        return _integer(value, f"{path}: {where}")

    def flag(value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise InputError(f"{path}: {where} must be true or false, got {value!r:.60}")
        return value

    res = mapping(need(d, "results", ""), "results")
    results = ResultsConfig(
        n_misses_allowed=integer(need(res, "n_misses_allowed", "results."), "results.n_misses_allowed"),
        iou_threshold=number(need(res, "iou_threshold", "results."), "results.iou_threshold"),
        err_3d_threshold_mm=number(need(res, "err_3d_threshold", "results."), "results.err_3d_threshold"),
    )
    if results.n_misses_allowed < 1:
        raise InputError(f"{path}: results.n_misses_allowed must be >= 1")
    subsets = []
    for name in SUBSETS:
        if name not in d:
            continue
        s = mapping(d[name], name)
        dir_value = need(s, "dir", f"{name}.")
        if not isinstance(dir_value, str) or not dir_value or "\0" in dir_value:
            raise InputError(f"{path}: {name}.dir must be a folder path, got {dir_value!r:.80}")
        subdir = need(s, "subdir", f"{name}.")
        anchors = need(s, "anchors", f"{name}.")
        anchors = {} if _placeholder(anchors) else mapping(anchors, f"{name}.anchors")
        cases = need(s, "cases", f"{name}.")
        cases = {} if _placeholder(cases) else mapping(cases, f"{name}.cases")
        probe = next((str(k) for k, v in cases.items() if not _placeholder(v) and is_relative(str(k))), None)
        root = _resolve_data_root(path, dir_value, subdir, probe) if is_relative(subdir) else None
        if root is None or not is_inside(subdir, root):  # checked again where it resolves: links may lead out
            raise InputError(f"{path}: {name}.subdir {subdir!r:.80} is not a folder inside the data folder")
        base = root / subdir
        videos = []
        for case_key, case_videos in cases.items():
            case_id = _id(case_key, path, f"{name}.cases key", "a case folder name")
            if _placeholder(case_videos):
                continue  # hidden in the reference's config until published
            for video_key in mapping(case_videos, f"{name}.cases.{case_id}"):
                video_id = _id(video_key, path, f"{name}.cases.{case_id} key", "a video folder name")
                where = f"{name}.anchors.{case_id}.{video_id}"
                try:
                    kp_anchors = _lookup(_lookup(anchors, case_key), video_key)
                except (KeyError, TypeError, AttributeError):
                    raise InputError(f"{path}: {where}: missing (one list of anchor frames per keypoint)") from None
                if not isinstance(kp_anchors, list) or not all(isinstance(kp, list) for kp in kp_anchors):
                    raise InputError(f"{path}: {where}: expected one list of anchor frames per keypoint, "
                                     f"got {kp_anchors!r:.60}")
                kp_anchors = tuple(tuple(integer(a, where) for a in kp) for kp in kp_anchors)
                if any(a < 0 for kp in kp_anchors for a in kp):
                    raise InputError(f"{path}: {where}: anchor frames must be >= 0")
                videos.append(VideoEntry(case_id, video_id, base / case_id / video_id, kp_anchors))
        n_min, n_max = need(s, "N_min", f"{name}."), need(s, "N_max", f"{name}.")
        if not videos and _placeholder(n_min) and _placeholder(n_max):
            n_min = n_max = 0  # an unpublished subset (the reference's `test`)
        n_min, n_max = integer(n_min, f"{name}.N_min"), integer(n_max, f"{name}.N_max")
        if n_min < 0 or n_max < 0:
            raise InputError(f"{path}: {name}.N_min and N_max must be >= 0, got {n_min}, {n_max}")
        subsets.append(Subset(name=name, n_min=n_min, n_max=n_max,
                              is_to_evaluate=flag(need(s, "is_to_evaluate", f"{name}."), f"{name}.is_to_evaluate"),
                              videos=tuple(videos)))
    if not subsets:
        raise InputError(f"{path}: no subset ({' or '.join(SUBSETS)}) found")
    return DatasetConfig(path=path, is_to_rectify=flag(d.get("is_to_rectify", True), "is_to_rectify"),
                         results=results, subsets=tuple(subsets))


def config_to_yaml(
    data_dir: str,
    subsets: dict[str, dict[str, Any]],
    results: ResultsConfig = ResultsConfig(),
    is_to_rectify: bool = True,
) -> str:
    """A dataset config the reference `main.py --config` reads unchanged (no downloads).

    `subsets[name]` holds: subdir, N_min, N_max, anchors {case: {video: [[...] per keypoint]}},
    files {case: {video: [file names]}}, is_to_evaluate. Both subsets are always written, since
    the reference reads both; a missing one is written empty and not evaluated.
    """
    out: dict[str, Any] = {
        "is_to_rectify": is_to_rectify,
        "results": {
            "n_misses_allowed": results.n_misses_allowed,
            "iou_threshold": results.iou_threshold,
            "err_3d_threshold": results.err_3d_threshold_mm,
        },
    }
    for name in SUBSETS:
        s = subsets.get(name, {})
        files = s.get("files", {})
        out[name] = {
            "is_to_download": False,
            "is_to_evaluate": bool(s.get("is_to_evaluate", bool(files))),
            "dir": data_dir,
            "subdir": s.get("subdir", name),
            "N_min": int(s.get("N_min", 1)),
            "N_max": int(s.get("N_max", 1)),
            "anchors": s.get("anchors", {}),
            "cases": {
                case: {video: {fname: f"{case}/{video}/{fname}" for fname in names} for video, names in vids.items()}
                for case, vids in files.items()
            },
        }
    return dump_yaml(out)
