"""Result files read for a report: `evaluate --json` (boxes) and `points --json` (point tracks), checked."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from synthsurg.errors import InputError

SUBSETS = ("validation", "test")
SCHEMA_VERSION = 2  # the oldest layout read: it has the per-anchor records and the EAO curve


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
    version = d.get("schema_version")
    if not isinstance(version, int) or version < SCHEMA_VERSION:
        raise InputError(f"{path}: schema_version {version!r}, expected {SCHEMA_VERSION} or later (write it again "
                         f"with this version's evaluate --json or points --json)")
    if "videos" in d and "overall" in d:  # points --json
        for key in ("videos", "overall", "tapvid_thresholds_px"):
            if not isinstance(d.get(key), (dict, list)):
                raise InputError(f"{path}: {key} missing or not a mapping")
        label = d.get("source", "")
        label = label.removeprefix("tracker ") if isinstance(label, str) and label.startswith("tracker ") else path.stem
        return PointResult(label, path, d)
    subsets = {k: v for k, v in d.items() if k in SUBSETS}
    if not subsets:
        raise InputError(f"{path}: no subset ({' or '.join(SUBSETS)}) in it: not an evaluate --json file")
    for name, s in subsets.items():
        for key in ("cases", "eao_curve", "n_min", "n_max"):
            if key not in s:
                raise InputError(f"{path}: {name}.{key} missing")
        if not isinstance(s["cases"], dict) or not isinstance(s["eao_curve"], list):
            raise InputError(f"{path}: {name}.cases must be a mapping and {name}.eao_curve a list")
        for case, c in s["cases"].items():
            if not isinstance(c, dict) or not isinstance(c.get("videos"), dict):
                raise InputError(f"{path}: {name}.cases.{case}.videos missing or not a mapping")
    tracker = d.get("tracker")
    return BoxResult(tracker if isinstance(tracker, str) and tracker else path.stem, path, str(d.get("dataset", "")),
                     subsets)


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
