"""Frames and clips for training code, on the toy dataset whose motion is known."""

import numpy as np

from synthsurg.surgt.loader import ClipIndex, iter_clips, iter_video


def test_frames_carry_their_gt_and_views(tiny_dataset):
    folder = tiny_dataset / "test" / "case_1" / "1"
    samples = list(iter_video(folder))
    assert [s.frame for s in samples] == list(range(30))
    s = samples[5]
    assert s.left.shape == s.right.shape == (48, 64, 3) and s.gt[0].box_left == (25, 14, 12, 12)
    # the toy texture moves 1 px right per frame: frame 6 is frame 5 shifted by one column (compared in
    # grey: H.264 halves the colour resolution of the random colour blocks)
    a, b = samples[5].left.mean(axis=2), samples[6].left.mean(axis=2)
    assert np.abs(b[:, 9:40] - a[:, 8:39]).mean() < np.abs(b[:, 9:40] - a[:, 9:40]).mean() / 2


def test_clips_slide_and_index(tiny_dataset):
    folder = tiny_dataset / "test" / "case_1" / "1"
    clips = list(iter_clips(folder, length=4, stride=5))
    assert [[s.frame for s in c] for c in clips][:2] == [[0, 1, 2, 3], [5, 6, 7, 8]] and len(clips) == 6
    index = ClipIndex.build(tiny_dataset, length=10, stride=10)
    assert len(index) == 3 * 3  # three 30-frame videos, clips at 0, 10, 20
    clip = index[4]
    assert [s.frame for s in clip] == list(range(10, 20)) and len(clip[0].gt) == 2  # case_1/2 has 2 keypoints


def test_clip_arrays_stack_views_boxes_and_flags(tiny_dataset):
    from synthsurg.surgt.loader import clip_arrays
    from synthsurg.surgt.toy import DISPARITY_PX

    folder = tiny_dataset / "test" / "case_1" / "2"  # keypoint 0 is not visible in 12..14, keypoint 1 difficult in 3..5
    clip = list(iter_video(folder))[10:16]
    a = clip_arrays(clip)
    assert a["left"].shape == (6, 48, 64, 3) and a["left"].dtype == np.uint8
    assert np.array_equal(a["left"][0], clip[0].left[..., ::-1])  # RGB
    assert a["boxes_left"].shape == (6, 2, 4) and list(a["frame"]) == list(range(10, 16))
    assert a["visible"][:, 0].tolist() == [True, True, False, False, False, True]
    assert np.isnan(a["boxes_left"][2:5, 0]).all() and not a["difficult"].any()
    # the toy point moves 1 px right per frame from u = 20, its right box DISPARITY_PX to the left
    assert a["boxes_left"][0, 0].tolist() == [30, 14, 12, 12]
    assert a["boxes_right"][5, 0].tolist() == [35 - DISPARITY_PX, 14, 12, 12]
    assert "flow_forward" not in a  # no dense.npz in the toy dataset
