"""Result files read for a report: `evaluate --json` (boxes) and `points --json` (point tracks), checked."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from synthsurg.errors import InputError
from synthsurg.points import score as points_score
from synthsurg.surgt import report as surgt_report

SUBSETS = ("validation", "test")
# the oldest layouts read: each writer's own (boxes: the per-anchor records and the EAO curve)
BOX_SCHEMA_VERSION = surgt_report.SCHEMA_VERSION
POINTS_SCHEMA_VERSION = 2  # 3 added worst_video, which the report reads where present
BOX_NUMBERS = ("rob_2d", "acc_2d", "err_2d", "rob_3d", "err_3d", "eao", "n_frames_rob")  # a number or null each
ANCHOR_FRAMES = ("anchor", "init_frame", "first_frame", "fail_2d_frame", "fail_3d_frame")  # "anchor" never null


@dataclass(frozen=True)
class BoxResult:
    """One tracker's `evaluate --json`: subset name -> its numbers (docs/report.md)."""

    label: str
    path: Path
    dataset: str
    subsets: dict[str, dict]


@dataclass(frozen=True)
class PointResult:
    """One tracker's `points --json`."""

    label: str
    path: Path
    data: dict


def read_result(path: Path) -> BoxResult | PointResult:
    """A result file, as a BoxResult or PointResult; an InputError names the file and what is wrong."""
    path = Path(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
        raise InputError(f"{path}: not a result file ({type(e).__name__})") from None
    if not isinstance(d, dict):
        raise InputError(f"{path}: not a result file (expected a JSON object)")
    if "videos" in d and "overall" in d:  # points --json
        _check_version(path, d, POINTS_SCHEMA_VERSION, "points --json")
        _check_points(path, d)
        label = d.get("source", "")
        label = label.removeprefix("tracker ") if isinstance(label, str) and label.startswith("tracker ") else path.stem
        return PointResult(label, path, d)
    _check_version(path, d, BOX_SCHEMA_VERSION, "evaluate --json")
    subsets = {k: v for k, v in d.items() if k in SUBSETS}
    if not subsets:
        raise InputError(f"{path}: no subset ({' or '.join(SUBSETS)}) in it: not an evaluate --json file")
    for name, s in subsets.items():
        _check_subset(path, name, s)
    tracker = d.get("tracker")
    return BoxResult(tracker if isinstance(tracker, str) and tracker else path.stem, path, str(d.get("dataset", "")),
                     subsets)


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _need(path: Path, ok: bool, field: str, what: str) -> None:
    if not ok:
        raise InputError(f"{path}: {field} must be {what}")


def _numbers(path: Path, d: dict, keys, where: str) -> None:
    """Each of keys, where present, a number or null."""
    for k in keys:
        _need(path, d.get(k) is None or _is_num(d[k]), f"{where}.{k}", "a number or null")


def _check_version(path: Path, d: dict, oldest: int, writer: str) -> None:
    version = d.get("schema_version")
    if not isinstance(version, int) or version < oldest:
        raise InputError(f"{path}: schema_version {version!r}, expected {oldest} or later (write it again "
                         f"with this version's {writer})")


def _check_anchor(path: Path, a, where: str) -> None:
    _need(path, isinstance(a, dict), where, "a mapping")
    _need(path, isinstance(a.get("anchor"), int), f"{where}.anchor", "a frame number")
    for k in ANCHOR_FRAMES[1:]:
        _need(path, k in a and (a[k] is None or isinstance(a[k], int)), f"{where}.{k}", "a frame number or null")
    _need(path, (a["init_frame"] is None) == (a["first_frame"] is None), f"{where}.first_frame",
          "null exactly when init_frame is")
    for k in ("box_left", "box_right"):
        boxes = a.get(k)
        _need(path, isinstance(boxes, list), f"{where}.{k}", "a list")
        for j, b in enumerate(boxes):
            _need(path, b is None or (isinstance(b, list) and len(b) == 4 and all(map(_is_num, b))),
                  f"{where}.{k}[{j}]", "null or [u, v, w, h]")
    _need(path, len(a["box_left"]) == len(a["box_right"]), f"{where}.box_right", "as long as box_left")


def _check_subset(path: Path, name: str, s) -> None:
    """Every field the report reads from one subset of `evaluate --json`."""
    _need(path, isinstance(s, dict), name, "a mapping")
    for key in ("cases", "eao_curve", "n_min", "n_max"):
        if key not in s:
            raise InputError(f"{path}: {name}.{key} missing")
    _need(path, isinstance(s["n_min"], int) and isinstance(s["n_max"], int), f"{name}.n_min and n_max", "integers")
    _need(path, isinstance(s["eao_curve"], list), f"{name}.eao_curve", "a list")
    for i, x in enumerate(s["eao_curve"]):
        _need(path, x is None or _is_num(x), f"{name}.eao_curve[{i}]", "a number or null")
    _numbers(path, s, BOX_NUMBERS, name)
    events = s.get("events", {})
    _need(path, isinstance(events, dict), f"{name}.events", "a mapping")
    for t, e in events.items():
        _need(path, isinstance(e, dict), f"{name}.events.{t}", "a mapping")
        _numbers(path, e, (*e,), f"{name}.events.{t}")
    _need(path, isinstance(s["cases"], dict), f"{name}.cases", "a mapping")
    for case, c in s["cases"].items():
        where = f"{name}.cases.{case}"
        _need(path, isinstance(c, dict) and isinstance(c.get("videos"), dict), f"{where}.videos", "a mapping")
        _numbers(path, c, BOX_NUMBERS, where)
        for video, v in c["videos"].items():
            vw = f"{where}.videos.{video}"
            _need(path, isinstance(v, dict), vw, "a mapping")
            _numbers(path, v, BOX_NUMBERS, vw)
            _need(path, isinstance(v.get("keypoints", []), list), f"{vw}.keypoints", "a list")
            for i, k in enumerate(v.get("keypoints", [])):
                kw = f"{vw}.keypoints[{i}]"
                _need(path, isinstance(k, dict) and isinstance(k.get("keypoint"), int), f"{kw}.keypoint", "an integer")
                _need(path, isinstance(k.get("anchors"), list), f"{kw}.anchors", "a list")
                for j, a in enumerate(k["anchors"]):
                    _check_anchor(path, a, f"{kw}.anchors[{j}]")


def _check_points(path: Path, d: dict) -> None:
    """Every field the report reads from `points --json`."""
    _need(path, isinstance(d["videos"], dict), "videos", "a mapping")
    _need(path, isinstance(d["overall"], dict), "overall", "a mapping")
    thr = d.get("tapvid_thresholds_px")
    _need(path, isinstance(thr, list) and thr and all(map(_is_num, thr)), "tapvid_thresholds_px",
          "a list of numbers")
    metrics = [("overall", d["overall"]), *((f"videos.{n}", m) for n, m in d["videos"].items())]
    tissue = d.get("tissue", {})
    _need(path, isinstance(tissue, dict), "tissue", "a mapping")
    _need(path, isinstance(tissue.get("overall", {}), dict), "tissue.overall", "a mapping")
    _need(path, isinstance(tissue.get("videos", {}), dict), "tissue.videos", "a mapping")
    metrics += [("tissue.overall", tissue.get("overall", {})),
                *((f"tissue.videos.{n}", m) for n, m in tissue.get("videos", {}).items())]
    for where, m in metrics:
        _need(path, isinstance(m, dict), where, "a mapping")
        _numbers(path, m, (*m,), where)
    presets = d.get("presets", {})
    _need(path, isinstance(presets, dict) and all(isinstance(p, str) for p in presets.values()), "presets",
          "a mapping of video to preset name")
    if "worst_video" in d:
        _check_worst(path, d["worst_video"], d["videos"])


def _check_worst(path: Path, w, videos: dict) -> None:
    """points --json's worst_video: the tracks the overlay draws (points_score.worst_video)."""
    _need(path, isinstance(w, dict), "worst_video", "a mapping")
    _need(path, w.get("video") in videos, "worst_video.video", "one of the videos scored")
    _need(path, _is_num(w.get("aj")), "worst_video.aj", "a number")
    k = None
    for key in ("track", "query_frame", "points_left", "occluded_left"):
        _need(path, isinstance(w.get(key), list) and len(w[key]) == (len(w["track"]) if k is None else k),
              f"worst_video.{key}", "a list, one entry per recorded query")
        k = len(w[key])
    for key in ("track", "query_frame"):
        _need(path, all(isinstance(x, int) and x >= 0 for x in w[key]), f"worst_video.{key}", "frame or track numbers")
    n_frames = {len(row) for key in ("points_left", "occluded_left") for row in w[key] if isinstance(row, list)}
    _need(path, all(isinstance(row, list) for key in ("points_left", "occluded_left") for row in w[key])
          and len(n_frames) <= 1, "worst_video.points_left and occluded_left", "lists of one length (the frames)")
    for i, row in enumerate(w["points_left"]):
        _need(path, all(p is None or (isinstance(p, list) and len(p) == 2 and all(map(_is_num, p))) for p in row),
              f"worst_video.points_left[{i}]", "null or [x, y] per frame")
    for i, row in enumerate(w["occluded_left"]):
        _need(path, all(x in (0, 1) and not isinstance(x, float) for x in row), f"worst_video.occluded_left[{i}]",
              "0 or 1 per frame")


def read_results(paths: list[Path]) -> list[BoxResult | PointResult]:
    """Every file, each labelled by its tracker; two with the same tracker get their file names added."""
    results = [read_result(p) for p in paths]
    labels = [r.label for r in results]
    out = []
    for r in results:
        if labels.count(r.label) > 1:
            r = dataclasses.replace(r, label=f"{r.label} ({r.path.stem})")
        out.append(r)
    return out
