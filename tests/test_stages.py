"""The frame loop of one video: a video is never written unscorable (keypoints, then the smoke, are redrawn; a
redraw is rendered only once its labels alone show it can be scored)."""

import math

import pytest

from synthsurg.errors import InputError
from synthsurg.format.rules import anchors, subsequence_lengths
from synthsurg.format.surgt import read_gt
from synthsurg.stages import render_video
from tests.conftest import tiny_spec


def smoky(smoke: float, n_frames: int = 12, difficult_smoke: float = 0.3):
    """Thick drifting smoke that makes a keypoint difficult above difficult_smoke: many first draws are
    unscorable."""
    return tiny_spec(video={"width_px": 96, "height_px": 64, "n_frames": n_frames}, tissue={"grid": 32, "texture_px": 128},
                     optics={"smoke": smoke}, truth={"difficult_smoke": difficult_smoke, "min_scored_fraction": 0.5},
                     tools={"passes_per_min": 0})


def test_every_smoky_video_has_an_anchor_followed_by_half_the_video(tmp_path):
    spec = smoky(0.45)
    need = math.ceil(0.5 * (12 - 1))  # clear frames reached after the anchor: 6
    redraws = 0
    for i in range(10):
        calls: list[int] = []
        render_video(spec, 0, i, tmp_path / str(i), f"case_1_{i}", 1, "llvm_ad_rgb", on_frames=calls.append)
        redraws += sum(c < 0 for c in calls)
        assert sum(calls) == 12  # a redraw takes back the frames it had counted
        assert sum(c < 0 for c in calls) <= 1  # only the first draw is rendered before its labels are known
        gt = read_gt(tmp_path / str(i) / "gt_rectified_0.yaml")
        a = anchors(gt, 96, 64, 50)
        assert a and max(subsequence_lengths(gt, a)) >= need, (i, a)
    assert redraws > 0  # the smoke did spoil first draws: the redraw was exercised


def test_a_video_that_cannot_be_scored_fails_with_one_line(tmp_path):
    with pytest.raises(InputError, match=r"video case_1_1: no keypoint with an anchor and 3 clear frames after it in 16 draws"):
        render_video(smoky(1.0, n_frames=6, difficult_smoke=0.0), 0, 0, tmp_path / "v", "case_1_1", 1, "llvm_ad_rgb")
    assert not list(tmp_path.iterdir())  # nothing left behind, not even a partial folder
