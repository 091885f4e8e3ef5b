"""Rectification as the SurgT tool does it, checked against geometry derived independently."""

from pathlib import Path

import cv2 as cv
import numpy as np
import pytest

from synthsurg.format.surgt import Calibration, read_calibration
from synthsurg.format.rectify import Rectifier, rectify_points, stereo_rectify
from synthsurg.format.video import read_frames, split_stereo

REAL = Path(__file__).resolve().parent / "real_clip"


def test_real_clip_rectifies_with_opencv_of_this_machine():
    calib = read_calibration(REAL / "calibration.yaml")
    rect = stereo_rectify(calib, 1280, 1024)
    # Q[3, 2] = -1 / Tx' where |Tx'| is the baseline: the norm of T
    assert 1.0 / abs(rect.q[3, 2]) == pytest.approx(np.linalg.norm(calib.t), rel=1e-9)
    # CALIB_ZERO_DISPARITY: both rectified principal points coincide
    assert rect.p1[0, 2] == pytest.approx(rect.p2[0, 2]) and rect.p1[1, 2] == pytest.approx(rect.p2[1, 2])
    rectifier = Rectifier.from_calibration(calib, 1280, 1024)
    frames = list(read_frames(REAL / "video.mp4"))
    assert len(frames) == 10 and frames[0].shape == (1024, 2560, 3)
    left, right = rectifier(*split_stereo(frames[0], "horizontal", 1280, 1024))
    assert left.shape == right.shape == (1024, 1280, 3) and left.mean() > 10


def test_points_of_a_distorted_rotated_rig_land_on_the_same_row_and_triangulate():
    # a rig with distortion and a small rotation: rectification is far from the identity
    k1 = np.array([[500.0, 0, 318.0], [0, 502.0, 241.0], [0, 0, 1]])
    k2 = np.array([[505.0, 0, 322.0], [0, 503.0, 239.0], [0, 0, 1]])
    r, _ = cv.Rodrigues(np.array([0.01, -0.02, 0.005]))
    calib = Calibration(k1, np.array([-0.1, 0.02, 0.001, -0.001, 0.0]), k2, np.array([-0.08, 0.01, 0, 0, 0]), r,
                        np.array([-5.0, 0.1, 0.05]))
    rect = stereo_rectify(calib, 640, 480)
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-20, 20, 20), rng.uniform(-15, 15, 20), rng.uniform(40, 120, 20)])
    raw_l, _ = cv.projectPoints(pts, np.zeros(3), np.zeros(3), calib.m1, calib.d1)
    rvec, _ = cv.Rodrigues(calib.r)
    raw_r, _ = cv.projectPoints(pts, rvec, calib.t, calib.m2, calib.d2)
    rl, rr = rectify_points(calib, rect, raw_l.reshape(-1, 2), raw_r.reshape(-1, 2))
    assert np.abs(rl[:, 1] - rr[:, 1]).max() < 1e-6  # same row in both rectified views
    disp = rl[:, 0] - rr[:, 0]
    hom = rect.q @ np.column_stack([rl, disp, np.ones(len(disp))]).T
    xyz = (hom[:3] / hom[3]).T
    assert np.abs(xyz - pts @ rect.r1.T).max() < 1e-6  # Q gives the point in the rectified left frame
