"""Case statistics on a hand-made dataset with known motion, ignore runs and discontinuities."""

import json

import numpy as np
import pytest

from synthsurg.cli import main
from synthsurg.surgt.stats import template_scores
from synthsurg.surgt.toy import moving_gt, write_dataset


def test_known_velocities_ignores_and_runs(tmp_path, capsys):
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
    assert st["ncc_ccorr"] > 0.97
    assert "NCC ccorr" in capsys.readouterr().out


def two_level_template(lo, hi):
    t = np.full((8, 12), lo, np.uint8)
    t[:, ::2] = hi
    t[2:4] = t[2:4, ::-1]  # not only columns: a 2D pattern
    return t


def test_both_nccs_on_hand_made_templates():
    t = two_level_template(10, 30)
    assert template_scores(t, t) == pytest.approx((1, 1), abs=1e-5)
    # brightness scaled (20, 60 = 2 T): both are scale-invariant
    assert template_scores(2 * t, t) == pytest.approx((1, 1), abs=1e-5)
    # plus an offset (30, 50 = T + 20): zero-mean ignores it; the raw cosine is
    # sum T (T + c) / sqrt(sum T^2 sum (T + c)^2), per pixel pair (10*30 + 30*50) / sqrt((100 + 900)(900 + 2500))
    ccoeff, ccorr = template_scores(t + 20, t)
    assert ccoeff == pytest.approx(1, abs=1e-5)
    assert ccorr == pytest.approx(1800 / np.sqrt(1000 * 3400), abs=1e-5) and ccorr < 1
    # the negative (255 - T: 245, 225): zero-mean -1; raw cosine (245*10 + 225*30) / sqrt((245^2 + 225^2) 1000)
    ccoeff, ccorr = template_scores(255 - t, t)
    assert ccoeff == pytest.approx(-1, abs=1e-5)
    assert ccorr == pytest.approx(9200 / np.sqrt((245 ** 2 + 225 ** 2) * 1000), abs=1e-5)
