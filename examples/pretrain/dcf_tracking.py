"""Online correlation-filter tracking of one view on a DCFNet's features (DCFNet's tracker).

A square region of CONTEXT box sizes around the box, resampled to the net's crop, gives the filter; on
each new frame the region at the last position is searched at three scales, the best response peak
moves the box, and the filter is updated by running averages. Boxes keep their aspect ratio.
"""

from __future__ import annotations

import numpy as np
import torch

from examples.pretrain.data import crop_square
from examples.pretrain.model import DCFNet, respond, solve_filter, subpixel_peak_px

CONTEXT = 5.0  # region side / box side
MIN_REGION_PX = 24.0
SCALES = (1 / 1.03, 1.0, 1.03)
SCALE_PENALTY = 0.985  # response factor for a scale change
SCALE_LR = 0.6  # share of a scale step applied to the box
MODEL_LR = 0.02  # running-average rate of the filter


def _tensor(crops: list[np.ndarray]) -> torch.Tensor:
    """BGR uint8 crops -> (B, 3, n, n) float RGB in [0, 1]."""
    return torch.from_numpy(np.stack(crops)[..., ::-1].copy()).permute(0, 3, 1, 2).float() / 255.0


class ViewTracker:
    """One view's DCF state: centre (x, y) px, box size (w, h) px, template spectrum and filter."""

    def __init__(self, net: DCFNet, image: np.ndarray, box):
        self.net = net
        u, v, w, h = (float(x) for x in box)
        self.centre = np.array([u + w / 2, v + h / 2])
        self.size = np.array([max(w, 1.0), max(h, 1.0)])
        self.xf, self.alpha_f = self._model(image)

    def region_px(self) -> float:
        return max(CONTEXT * float(np.sqrt(self.size.prod())), MIN_REGION_PX)

    @torch.no_grad()
    def _model(self, image: np.ndarray):
        n = self.net.config.crop_px
        feat = self.net.embed(_tensor([crop_square(image, tuple(self.centre), self.region_px(), n)]))
        return torch.fft.rfft2(feat), solve_filter(feat, self.net.label, self.net.config.ridge)

    @torch.no_grad()
    def update(self, image: np.ndarray) -> tuple[float, float, float, float]:
        n = self.net.config.crop_px
        side = self.region_px()
        crops = [crop_square(image, tuple(self.centre), side * s, n) for s in SCALES]
        z = self.net.embed(_tensor(crops))
        resp = respond(self.xf, self.alpha_f, z)  # (scales, n, n)
        peaks = resp.reshape(len(SCALES), -1).max(1).values
        peaks = peaks * torch.tensor([1.0 if s == 1.0 else SCALE_PENALTY for s in SCALES])
        best = int(peaks.argmax())
        dy, dx = subpixel_peak_px(resp[best:best + 1])[0].tolist()
        self.centre = self.centre + np.array([dx, dy]) * side * SCALES[best] / n
        self.size = self.size * (1 - SCALE_LR + SCALE_LR * SCALES[best])
        xf, alpha_f = self._model(image)
        self.xf = (1 - MODEL_LR) * self.xf + MODEL_LR * xf
        self.alpha_f = (1 - MODEL_LR) * self.alpha_f + MODEL_LR * alpha_f
        return self.box()

    def box(self) -> tuple[float, float, float, float]:
        w, h = self.size
        return (float(self.centre[0] - w / 2), float(self.centre[1] - h / 2), float(w), float(h))
