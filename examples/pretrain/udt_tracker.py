"""The trained net as a SurgT tracker: `--tracker examples.pretrain.udt_tracker:UDTTracker`.

Each view is tracked on its own by the correlation filter on the net's features (dcf_tracking.py).
The checkpoint is $SYNTHSURG_UDT_CHECKPOINT, or examples/pretrain/udt.pt beside this file; the value
`random` gives the untrained net (seed 0), the baseline. The net runs on the CPU, one thread. It is loaded when this module is imported, so a
missing file stops the evaluator at once with one line (exit 2). Run from the repository root (so that
`examples` is importable), e.g.
    SYNTHSURG_UDT_CHECKPOINT=/work/ckpt/mixed50.pt python -m synthsurg evaluate DATASET \\
        --tracker examples.pretrain.udt_tracker:UDTTracker
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from examples.pretrain.dcf_tracking import ViewTracker
from examples.pretrain.model import load_net

DEFAULT_CHECKPOINT = Path(__file__).with_name("udt.pt")
ENV = "SYNTHSURG_UDT_CHECKPOINT"
NET = load_net(os.environ.get(ENV) or str(DEFAULT_CHECKPOINT), ENV)


class UDTTracker:
    """SurgT interface: UDTTracker(im_left, im_right, bbox_left, bbox_right), then tracker_update(l, r)."""

    def __init__(self, im_left: np.ndarray, im_right: np.ndarray, bbox_left, bbox_right):
        self.left = ViewTracker(NET, im_left, bbox_left)
        self.right = ViewTracker(NET, im_right, bbox_right) if bbox_right is not None else None

    def tracker_update(self, im_left: np.ndarray, im_right: np.ndarray):
        return self.left.update(im_left), (self.right.update(im_right) if self.right is not None else None)
