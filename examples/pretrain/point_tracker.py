"""A trained encoder + head as a streaming point tracker for `python -m synthsurg points`:

    SYNTHSURG_POINT_CHECKPOINT=examples/pretrain/checkpoints/selfsup.pt \\
        python -m synthsurg points DATASET --tracker examples.pretrain.point_tracker:PointTracker

The checkpoint (with its tuned head) is loaded when the module is imported, so a missing or bad one stops
the command with one line naming it. Works at any resolution (the encoder is fully convolutional).
"""

from __future__ import annotations

import os

import cv2 as cv
import numpy as np
import torch

from examples.pretrain.model import head_step, load_checkpoint, sample_features, to_tensor
from synthsurg.errors import InputError

ENV = "SYNTHSURG_POINT_CHECKPOINT"


def _load():
    path = os.environ.get(ENV)
    if not path:
        raise InputError(f"{ENV} is not set (the path of a checkpoint, e.g. examples/pretrain/checkpoints/selfsup.pt)")
    try:
        return load_checkpoint(path)
    except ValueError as e:
        raise InputError(f"{ENV}: {e}") from None


NET, HEAD, META = _load()


class PointTracker:
    """The study's head over the checkpoint's features, one frame at a time (examples/pretrain/model.py)."""

    def __init__(self, im_left, im_right, query_points_left):
        self.points = torch.as_tensor(np.asarray(query_points_left, np.float32).reshape(-1, 2))
        with torch.no_grad():
            self.query = sample_features(self._features(im_left), self.points)

    @staticmethod
    def _features(im_bgr: np.ndarray) -> torch.Tensor:
        return NET(to_tensor(cv.cvtColor(im_bgr, cv.COLOR_BGR2RGB)[None]))[0]

    def update(self, im_left, im_right):
        with torch.no_grad():
            self.points, best = head_step(self._features(im_left), self.query, self.points, HEAD)
        return self.points.numpy().astype(np.float64), (best >= HEAD.threshold).numpy()
