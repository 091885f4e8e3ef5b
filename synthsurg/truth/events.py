"""Event labels per keypoint, in the layout of the SurgT event annotations
(BrunoSil22/SurgT-Challenge-Event-Annotations, annotations/<Subset>/case_C_V_events.json), derived
from the simulation.

events_K.json beside gt_rectified_K.yaml: {"video_id": "case_C_V", "dataset": "synthsurg",
"anchors": [frames], "events": [{"type", "start_frame", "end_frame"}]}; frames zero-based,
end_frame inclusive, events may overlap. Types, per frame:
  i_o  instrument occlusion: a tool hides the keypoint, or most of its 2.5 mm patch
  o_o  organ occlusion: tissue (a fold, the organ's own curvature) hides the keypoint
  o_f  out of frame: the keypoint is outside a rectified view (or behind a camera)
  f    fast movement: image motion above the difficulty threshold
  d    deformation: a tool tip presses the tissue within 2 push radii of the keypoint
  s    smoke: the haze in front of the keypoint makes it difficult (truth.difficult_smoke)
  o    other: a saturated specular highlight on the keypoint
"""

from __future__ import annotations

from typing import Sequence

from synthsurg.surgt.format import EVENT_TYPES

REASON_TYPES = {"occluded_tool": "i_o", "hidden": "i_o", "occluded_tissue": "o_o", "out_of_view": "o_f", "motion": "f",
                "smoke": "s", "highlight": "o", "blood": "o"}


def runs(flags: Sequence[bool]) -> list[tuple[int, int]]:
    """(start, end) inclusive of each run of True."""
    out, start = [], None
    for i, x in enumerate(list(flags) + [False]):
        if x and start is None:
            start = i
        elif not x and start is not None:
            out.append((start, i - 1))
            start = None
    return out


def frame_types(reasons: str, deformed: bool) -> set[str]:
    types = {REASON_TYPES[r] for r in reasons.split("+") if r in REASON_TYPES}
    if deformed:
        types.add("d")
    return types


def events(per_frame: Sequence[set[str]]) -> list[dict]:
    """per_frame[f]: the event types of one keypoint at frame f -> spans, sorted by type, then start."""
    return [{"type": t, "start_frame": a, "end_frame": b}
            for t in EVENT_TYPES for a, b in runs([t in types for types in per_frame])]


def annotation(video_id: str, anchors: list[int], per_frame: Sequence[set[str]]) -> dict:
    """One keypoint's events_K.json."""
    return {"video_id": video_id, "dataset": "synthsurg", "anchors": list(anchors), "events": events(per_frame)}
