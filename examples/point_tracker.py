"""A minimal point tracker to copy from: pyramidal Lucas-Kanade optical flow, frame to frame, left view.

    python -m synthsurg points DATASET --tracker examples.point_tracker:PointTracker

The class is built on the queries' frame with the rectified left and right images (BGR uint8) and the
query points [N, 2] (x, y) in pixels; `update` gets each later frame and returns the points [N, 2] on it
and whether each is visible. (It may also return the points in the right view, for the 3D scores.)
"""

from __future__ import annotations

import cv2 as cv
import numpy as np


class PointTracker:
    window_px = 21  # LK's window

    def __init__(self, im_left: np.ndarray, im_right: np.ndarray, query_points_left: np.ndarray):
        self.gray = cv.cvtColor(im_left, cv.COLOR_BGR2GRAY)
        self.points = np.asarray(query_points_left, np.float32).reshape(-1, 2)
        self.visible = np.ones(len(self.points), bool)

    def update(self, im_left: np.ndarray, im_right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gray = cv.cvtColor(im_left, cv.COLOR_BGR2GRAY)
        moved, found, _ = cv.calcOpticalFlowPyrLK(self.gray, gray, self.points.reshape(-1, 1, 2), None,
                                                  winSize=(self.window_px, self.window_px), maxLevel=3)
        found = found.reshape(-1).astype(bool)
        moved = moved.reshape(-1, 2)
        h, w = gray.shape
        inside = (moved[:, 0] >= 0) & (moved[:, 0] <= w - 1) & (moved[:, 1] >= 0) & (moved[:, 1] <= h - 1)
        self.visible = self.visible & found & inside  # a point once lost stays lost
        self.points = np.where(self.visible[:, None], moved, self.points)
        self.gray = gray
        return self.points.astype(np.float64), self.visible.copy()
