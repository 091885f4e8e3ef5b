"""The frame loop of one video: a video is never written unscorable (keypoints, then the smoke, are redrawn; a
redraw is rendered only once its labels alone show it can be scored)."""

import math

import pytest

from synthsurg.errors import InputError
from synthsurg.format.rules import anchors, subsequence_lengths
from synthsurg.format.surgt import read_gt
from synthsurg.outputs import VideoOutputs
from synthsurg.stages import _frames, draw, labels_only, render_video
from tests.conftest import tiny_spec

LLVM = VideoOutputs(variant="llvm_ad_rgb")  # one keypoint, no tracks, no dense fields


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
        render_video(spec, 0, i, tmp_path / str(i), f"case_1_{i}", LLVM, on_frames=calls.append)
        redraws += sum(c < 0 for c in calls)
        assert sum(calls) == 12  # a redraw takes back the frames it had counted
        assert sum(c < 0 for c in calls) <= 1  # only the first draw is rendered before its labels are known
        gt = read_gt(tmp_path / str(i) / "gt_rectified_0.yaml")
        a = anchors(gt, 96, 64, 50)
        assert a and max(subsequence_lengths(gt, a)) >= need, (i, a)
    assert redraws > 0  # the smoke did spoil first draws: the redraw was exercised


def test_a_video_that_cannot_be_scored_fails_with_one_line(tmp_path):
    calls: list[int] = []
    with pytest.raises(InputError, match=r"video case_1_1: no keypoint with an anchor and 3 clear frames after it in 16 draws"):
        render_video(smoky(1.0, n_frames=6, difficult_smoke=0.0), 0, 0, tmp_path / "v", "case_1_1", LLVM,
                     on_frames=calls.append)
    assert calls == [1] * 6 + [-6]  # the first draw is rendered; the 15 redraws fail on their labels alone
    assert not list(tmp_path.iterdir())  # nothing left behind, not even a partial folder


def video_setup(spec, index: int):
    """Video `index`'s world (seed 0), rectification and ideal views as render_video makes them; a 1-spp renderer."""
    from synthsurg.format.rectify import stereo_rectify
    from synthsurg.render.renderer import MitsubaRenderer
    from synthsurg.world.rig import ideal_view
    from synthsurg.world.timeline import build_world

    world = build_world(spec, 0, index)
    rig = world.rig
    rect = stereo_rectify(rig.calibration(), rig.width_px, rig.height_px)
    views = tuple(ideal_view(k, d, rig.width_px, rig.height_px) for k, d in ((rig.k_left, rig.d_left),
                                                                          (rig.k_right, rig.d_right)))
    return world, rect, views, MitsubaRenderer(world, views, 1, "llvm_ad_rgb")


def test_the_labels_alone_are_the_rendered_videos_labels(tmp_path):
    """labels_only gives exactly the truth the frame loop then gives for the same keypoint, with the tissue
    rising and falling 20 mm a second (so labels cast against another frame's geometry would differ)."""
    from synthsurg.render.optics import Endoscope
    from synthsurg.rng import child_rng
    from synthsurg.truth.video_truth import VideoTruth

    spec = tiny_spec(video={"width_px": 96, "height_px": 64, "n_frames": 10}, tissue={"grid": 32, "texture_px": 128},
                     motion={"breathing_mm": (20.0, 20.0), "breathing_hz": (1.0, 1.0)})
    world, rect, views, renderer = video_setup(spec, 0)
    rig = world.rig
    points, _ = draw(world, renderer, rect, 1, 0, 0, 0)
    alone = labels_only(world, renderer, VideoTruth(world, rect, points, 0, None))
    endoscope = Endoscope(spec.optics, views, spec.video.stack, rig.width_px, rig.height_px, spec.video.fps_hz,
                          lambda f: child_rng(0, "noise", f), 0)
    rendered, _ = _frames(world, renderer, rect, VideoTruth(world, rect, points, 0, None), endoscope, tmp_path, False,
                          lambda n: None)
    assert alone == rendered


def panning(**truth):
    """Fast long robotic moves: the keypoints leave the view, each at its own time."""
    return tiny_spec(video={"width_px": 96, "height_px": 64, "n_frames": 24}, tissue={"grid": 32, "texture_px": 128},
                     camera={"path": "robotic", "move_mm": (25.0, 30.0), "move_s": (0.3, 0.4), "hold_s": (0.0, 0.1),
                             "wander_mm": 60.0}, tools={"passes_per_min": 0}, truth=truth)


def drawn_and_labelled(spec, index: int):
    """The points video `index` draws first, and their labels (ray casts alone)."""
    from synthsurg.truth.video_truth import VideoTruth

    world, rect, _, renderer = video_setup(spec, index)
    points, smoke = draw(world, renderer, rect, 1, 0, index, 0)
    return points, labels_only(world, renderer, VideoTruth(world, rect, points, smoke, None))


def written_point(folder):
    from synthsurg.format.gt_exact import read_exact

    exact = read_exact(folder / "gt_exact_0.csv")
    return exact.face, exact.bary


def test_of_several_candidates_the_video_keeps_the_one_clear_in_most_frames(tmp_path):
    """truth.draw_candidates 3: the whole video labels the three candidates (and RESERVE more) and keeps the
    candidate visible and not difficult in the most frames."""
    from synthsurg.truth.video_truth import RESERVE

    spec = panning(min_scored_fraction=0.2, draw_candidates=3)
    points, labelled = drawn_and_labelled(spec, 1)  # video 1: its first candidate is not its clearest
    assert len(points) == 3 + RESERVE
    clear = [sum(kf.visible and not kf.difficult for kf in kp.frames) for kp in labelled[:3]]
    best = clear.index(max(clear))
    assert labelled[0].longest_subsequence() >= 5 <= labelled[best].longest_subsequence()  # both can be scored
    assert best != 0, clear  # so one candidate would have kept the first
    calls: list[int] = []
    render_video(spec, 0, 1, tmp_path / "v", "case_1_1", LLVM, on_frames=calls.append)
    assert written_point(tmp_path / "v") == (points[best].face, pytest.approx(points[best].bary))
    assert calls == [1] * 24


def test_a_reserve_keypoint_replaces_an_unscorable_one_without_a_second_render(tmp_path):
    """One candidate that leaves the view too early to be scored (12 clear frames needed after its anchor):
    the first reserve that can be scored is written, and the video is rendered once."""
    spec = panning(min_scored_fraction=0.5)
    points, labelled = drawn_and_labelled(spec, 12)
    lengths = [kp.longest_subsequence() for kp in labelled]
    assert lengths[0] < 12 <= lengths[1], lengths
    calls: list[int] = []
    render_video(spec, 0, 12, tmp_path / "v", "case_1_13", LLVM, on_frames=calls.append)
    assert written_point(tmp_path / "v") == (points[1].face, pytest.approx(points[1].bary))
    assert calls == [1] * 24  # no redraw
