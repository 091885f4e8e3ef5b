"""Built-in trackers: registry, the disparity rescaling of csrt-stereo, OpenCV trackers on a toy video."""

import json
import subprocess
import sys

import numpy as np
import pytest

from synthsurg.cli import main
from synthsurg.errors import InputError
from synthsurg.trackers import get_tracker
from synthsurg.trackers.opencv import CSRTStereoTracker


class Fixed:
    def __init__(self, box):
        self.box = box

    def update(self, im):
        return True, self.box


def test_csrt_stereo_scales_boxes_by_the_disparity_ratio():
    im = np.random.default_rng(0).integers(0, 255, (64, 96, 3), dtype=np.uint8)
    t = CSRTStereoTracker(im, im, (40, 20, 10, 8), (30, 20, 10, 8))  # centres 45 and 35: disparity 10
    t.t_left, t.t_right = Fixed((50, 20, 10, 8)), Fixed((30, 20, 10, 8))  # centres 55, 35: disparity 20
    box_l, box_r = t.tracker_update(im, im)
    assert box_l == pytest.approx((55 - 10, 24 - 8, 20, 16)) and box_r == pytest.approx((35 - 10, 24 - 8, 20, 16))


@pytest.mark.parametrize("name", ["oracle-shift=x", "oracle-scale=0", "oracle-dropout=2", "nosuch", "nomodule_xyz:T",
                                  "json:NoSuchClass"])
def test_bad_tracker_names(name):
    with pytest.raises(InputError, match=name.split("=")[0].split(":")[0]):
        get_tracker(name)


@pytest.mark.parametrize("name", ["kcf", "mil", "csrt-stereo", "oracle-scale=1.25", "oracle-dropout=0.2"])
def test_trackers_run_without_errors(tiny_dataset, tmp_path, name):
    out = tmp_path / "s.json"
    assert main(["evaluate", str(tiny_dataset), "--tracker", name, "--json", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())["test"]
    assert d["tracker_errors"] == [] and 0 <= d["rob_2d"] <= 1
    if name == "oracle-scale=1.25":
        assert d["acc_2d"] == pytest.approx((1 / 1.25) ** 2)  # a box scaled by k about its centre: IoU 1/k^2


def test_evaluator_does_not_need_mitsuba(tiny_dataset):
    code = ("import sys; sys.modules['mitsuba'] = None; sys.modules['drjit'] = None; sys.modules['trimesh'] = None\n"
            "from synthsurg.cli import main\n"
            f"raise SystemExit(main(['evaluate', {str(tiny_dataset)!r}, '--tracker', 'oracle', '--quiet']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
