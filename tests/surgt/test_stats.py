"""Case statistics on a hand-made dataset with known motion, ignore runs and discontinuities."""

import json

import numpy as np
import pytest

from synthsurg.cli import main
from synthsurg.surgt.toy import moving_gt, write_dataset


def test_known_velocities_ignores_and_runs(tmp_path):
    n, s = 30, 2
    gt = moving_gt(n, shift_px=s, invisible=[5, 6, 7, 20], difficult=[25])
    root = write_dataset(tmp_path / "ds", {("case_1", "1"): ([gt], [[0, 10]])}, shift_px=s)
    out = tmp_path / "stats.json"
    assert main(["stats", str(root), "--json", str(out)]) == 0
    st = json.loads(out.read_text())["test"]["case_1"]
    # boxes move s px per frame; labelled pairs only (frames 4-5, 7-8, ... are skipped)
    assert st["vel_2d_px_per_frame"] == pytest.approx(s)
    # toy rig: f 100 px, baseline 5 mm, disparity 10 px -> Z = 50 mm, so s px = s * 50 / 100 mm
    assert st["vel_3d_mm_per_frame"] == pytest.approx(s * 0.5)
    # distance to the centre (X, Y, Z) with X = (u - cx) Z / f, cx = 31.5, cy = 23.5; u = 20 + 6 + i s
    labelled = [i for i in range(n) if i not in (5, 6, 7, 20, 25)]
    x = (20 + 6 + np.array(labelled) * s - 31.5) * 0.5
    y = (14 + 6 - 23.5) * 0.5
    d = np.sqrt(x ** 2 + y ** 2 + 50 ** 2)
    assert st["distance_range_mm"] == pytest.approx(d.max() - d.min(), abs=1e-6)
    assert st["ignore_pct"] == pytest.approx(100 * 5 / 30)
    assert st["discontinuities"] == 3  # runs 5-7, 20, 25
    assert st["ncc"] > 0.97  # the texture moves exactly with the box (lossy video: not exactly 1)
