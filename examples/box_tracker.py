"""A minimal SurgT box tracker to copy from: template matching in each view.

    python -m synthsurg evaluate DATASET --tracker examples.box_tracker:BoxTracker

The interface is the SurgT reference's: the class is built on the anchor frame with the rectified left and
right images (BGR uint8) and the integer boxes (u, v, w, h) there; `tracker_update` gets each later frame
and returns the two boxes, or None for a view where the target is lost.
"""

from __future__ import annotations

import cv2 as cv
import numpy as np

Box = tuple[int, int, int, int]


class _View:
    """One view: the anchor's patch, searched for near the last box by normalised cross-correlation."""

    def __init__(self, image: np.ndarray, box: Box, search_px: int, min_score: float):
        u, v, w, h = box
        self.template = cv.cvtColor(image, cv.COLOR_BGR2GRAY)[v:v + h, u:u + w]
        self.box, self.search_px, self.min_score = box, search_px, min_score

    def update(self, image: np.ndarray) -> Box | None:
        gray = cv.cvtColor(image, cv.COLOR_BGR2GRAY)
        u, v, w, h = self.box
        x0, y0 = max(0, u - self.search_px), max(0, v - self.search_px)
        window = gray[y0:v + h + self.search_px, x0:u + w + self.search_px]
        if window.shape[0] < h or window.shape[1] < w or self.template.size == 0:
            return None
        scores = cv.matchTemplate(window, self.template, cv.TM_CCOEFF_NORMED)
        _, best, _, (dx, dy) = cv.minMaxLoc(scores)
        if best < self.min_score:
            return None  # lost: keep looking around the last box
        self.box = (x0 + dx, y0 + dy, w, h)
        return self.box


class BoxTracker:
    search_px = 16  # how far the target may move between frames
    min_score = 0.5  # correlation below which the target counts as lost

    def __init__(self, im_left: np.ndarray, im_right: np.ndarray, bbox_left: Box, bbox_right: Box):
        self.views = [_View(im, box, self.search_px, self.min_score) for im, box in
                      ((im_left, bbox_left), (im_right, bbox_right))]

    def tracker_update(self, im_left: np.ndarray, im_right: np.ndarray) -> tuple[Box | None, Box | None]:
        return self.views[0].update(im_left), self.views[1].update(im_right)
