"""Anchors (tracker start frames) and the EAO window, from the ground truth alone."""

from __future__ import annotations

from typing import Sequence

from synthsurg.surgt.format import GTFrame
from synthsurg.surgt.protocol import box_inside_image, terminator_frame


def clear(g: GTFrame, width_px: int, height_px: int) -> bool:
    """A frame a tracker can start on: visible, not difficult, both boxes inside the image."""
    return g.visible and not g.difficult and box_inside_image(g.box_left, width_px, height_px) \
        and box_inside_image(g.box_right, width_px, height_px)


def anchors(gt: Sequence[GTFrame], width_px: int, height_px: int, spacing_frames: int = 50) -> list[int]:
    """About every `spacing_frames`: the first clear frame at or after each multiple, before the last clear one."""
    end = terminator_frame(gt)
    out: list[int] = []
    for start in range(0, len(gt), spacing_frames):
        f = next((i for i in range(max(start, out[-1] + 1 if out else 0), end) if clear(gt[i], width_px, height_px)),
                 None)
        if f is not None and f < end:
            out.append(f)
    return out


def subsequence_lengths(gt: Sequence[GTFrame], anchor_frames: Sequence[int]) -> list[int]:
    """Length of each anchor's sub-sequence for a tracker that never fails: terminator - anchor."""
    end = terminator_frame(gt)
    return [end - a for a in anchor_frames]
