"""gt_exact_K.csv: the exact truth of keypoint K beside its gt_rectified_K.yaml, written and read here.

One row per frame: frame, visible, difficult, reasons, u_left_px, v_left_px, u_right_px, v_right_px,
x_rect_mm, y_rect_mm, z_rect_mm. Positions are floats in the rectified views (OpenCV: pixel i's centre
at i), the point is in the rectified left camera frame (the frame the rectification's Q reconstructs).
A first comment line names the keypoint's material point (tissue face and barycentric coordinates).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synthsurg.errors import InputError
from synthsurg.format.surgt import GTFrame

HEADER = ("frame,visible,difficult,reasons,u_left_px,v_left_px,u_right_px,v_right_px,"
          "x_rect_mm,y_rect_mm,z_rect_mm")
# why a frame is not visible or difficult: out_of_view, back_facing, occluded_tool, occluded_tissue,
# occluded_suture (a needle or its thread), occluded_gauze (the point itself, and by what); motion, hidden_tool,
# hidden_tissue, hidden_suture, hidden_gauze (most of its 2.5 mm patch hidden, and by what), highlight, smoke,
# blood; span (a short gap inside a difficult span)
REASONS = ("out_of_view", "back_facing", "occluded_tool", "occluded_tissue", "motion", "hidden_tool",
           "hidden_tissue", "highlight", "smoke", "blood", "span", "occluded_suture", "hidden_suture",
           "occluded_gauze", "hidden_gauze")


@dataclass(frozen=True)
class KeypointFrame:
    """Exact truth of one keypoint in one frame (rectified pixels, mm in the rectified left frame)."""

    uv_left: tuple[float, float]
    uv_right: tuple[float, float]
    point_rect_mm: tuple[float, float, float]
    visible: bool
    difficult: bool
    reasons: str  # "+"-joined REASONS
    box_left: tuple[int, int, int, int] | None
    box_right: tuple[int, int, int, int] | None

    def gt(self) -> GTFrame:
        if not self.visible:
            return GTFrame(False, False, None, None)
        return GTFrame(True, self.difficult, self.box_left, self.box_right)


@dataclass(frozen=True, eq=False)
class ExactTruth:
    """A read gt_exact_K.csv: the material point and, per frame, the numbers and the reasons."""

    face: int
    bary: tuple[float, float, float]
    visible: np.ndarray  # (T,) bool
    difficult: np.ndarray  # (T,) bool
    reasons: tuple[str, ...]
    uv_left: np.ndarray  # (T, 2) px
    uv_right: np.ndarray  # (T, 2) px
    point_rect_mm: np.ndarray  # (T, 3)


def exact_csv(frames: list[KeypointFrame], k: int, face: int, bary) -> str:
    lines = [f"# synthsurg exact ground truth, keypoint {k}: tissue face {face}, barycentric "
             f"{' '.join(repr(float(b)) for b in bary)}", HEADER]
    for i, f in enumerate(frames):
        lines.append(",".join([str(i), str(int(f.visible)), str(int(f.difficult)), f.reasons,
                               *(repr(x) for x in (*f.uv_left, *f.uv_right, *f.point_rect_mm))]))
    return "\n".join(lines) + "\n"


def read_exact(path: Path) -> ExactTruth:
    """A gt_exact_K.csv; anything malformed is an InputError naming the file and line."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    if len(lines) < 2 or lines[1] != HEADER:
        raise InputError(f"{path}: not a gt_exact file (expected a comment line, then the header {HEADER!r})")
    words = lines[0].replace(",", " ").split()
    try:
        face = int(words[words.index("face") + 1])
        bary = tuple(float(x) for x in words[words.index("barycentric") + 1:])
        if len(bary) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise InputError(f"{path}: line 1 does not name the material point (face F, barycentric a b c)") from None
    nums, reasons = [], []
    for i, line in enumerate(lines[2:]):
        cells = line.split(",")
        try:
            if len(cells) != 11 or int(cells[0]) != i:
                raise ValueError
            row = [float(x) for x in (cells[1], cells[2], *cells[4:])]
        except ValueError:
            raise InputError(f"{path}: line {i + 3}: expected frame {i} and 11 comma-separated fields") from None
        if cells[1] not in ("0", "1") or cells[2] not in ("0", "1"):
            raise InputError(f"{path}: line {i + 3}: visible and difficult must be 0 or 1, got {cells[1]!r:.20}, "
                             f"{cells[2]!r:.20}")
        unknown = [r for r in cells[3].split("+") if r and r not in REASONS]
        if unknown:
            raise InputError(f"{path}: line {i + 3}: unknown reason {unknown[0]!r}")
        nums.append(row)
        reasons.append(cells[3])
    a = np.array(nums, np.float64).reshape(-1, 9)
    return ExactTruth(face, bary, a[:, 0] != 0, a[:, 1] != 0, tuple(reasons), a[:, 2:4], a[:, 4:6], a[:, 6:9])
