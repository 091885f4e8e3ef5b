"""Event labels per keypoint, in the layout of the SurgT event annotations
(BrunoSil22/SurgT-Challenge-Event-Annotations, annotations/<Subset>/case_C_V_events.json), derived
from the simulation.

The file itself (events_K.json beside gt_rectified_K.yaml) is synthsurg.format.events. Types, per frame:
  i_o  instrument occlusion: a tool hides the keypoint, or most of the hidden part of its 2.5 mm patch
  g_o  gauze occlusion: a gauze swab hides the keypoint, or most of the hidden part of its patch
  n_o  needle/suture occlusion: a needle or its thread hides the keypoint, or most of the hidden part of its patch
  o_o  organ occlusion: tissue (a lobe, a fold, the organ's own curvature) hides the keypoint, or most of
       the hidden part of its patch
  o_f  out of frame: the keypoint is outside a rectified view (or behind a camera)
  f    fast movement: image motion above the difficulty threshold
  d    deformation: a tool tip presses the tissue within 2 push radii of the keypoint
  s    smoke: the haze in front of the keypoint makes it difficult (truth.difficult_smoke)
  o    other: a saturated specular highlight, or blood, on the keypoint
"""

from __future__ import annotations

REASON_TYPES = {"occluded_tool": "i_o", "hidden_tool": "i_o", "occluded_tissue": "o_o", "hidden_tissue": "o_o",
                "occluded_suture": "n_o", "hidden_suture": "n_o", "occluded_gauze": "g_o", "hidden_gauze": "g_o",
                "out_of_view": "o_f", "motion": "f", "smoke": "s", "highlight": "o", "blood": "o"}


def frame_types(reasons: str, deformed: bool) -> set[str]:
    """The event types of one keypoint in one frame, from its reasons and whether a tool presses near it."""
    types = {REASON_TYPES[r] for r in reasons.split("+") if r in REASON_TYPES}
    if deformed:
        types.add("d")
    return types
