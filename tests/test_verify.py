"""verify's checks on hand-made datasets (the generated one is checked end to end in test_generate)."""

from collections import Counter
from pathlib import Path

from synthsurg.format import surgt
from synthsurg.format.surgt import read_config
from synthsurg.surgt.protocol import load_video
from synthsurg.surgt.toy import moving_gt, write_dataset
from synthsurg.verify import _verify_anchors, verify


def test_a_keypoint_without_an_anchor_or_a_video_short_of_the_window_is_flagged(tmp_path):
    n = 30
    root = write_dataset(tmp_path / "ds", {
        ("case_1", "1"): ([moving_gt(n)], [[0]]),  # terminator 29: a sub-sequence of 29 frames
        ("case_1", "2"): ([moving_gt(n), moving_gt(n)], [[0], []]),  # keypoint 1 has no anchor
        ("case_2", "1"): ([moving_gt(n)], [[20]]),  # 29 - 20 = 9 frames: short of N_min = 10
        ("case_2", "2"): ([moving_gt(n), moving_gt(n)], [[20], [0]]),  # one keypoint short, the other reaches it
    }, n_min=10, n_max=20)
    test = read_config(root / "config.yaml").subsets[-1]
    found = {(v.case, v.video): _verify_anchors(v, load_video(v.path).gt, test.n_min) for v in test.videos}
    assert found[("case_1", "1")] == [] and found[("case_2", "2")] == []
    assert found[("case_1", "2")] == ["case_1/2: keypoint 1 has no anchor: it cannot be scored"]
    assert found[("case_2", "1")] == ["case_2/1: no anchor is followed by a clear frame N_min = 10 frames later: the "
                                      "video adds nothing to the EAO"]


def test_each_gt_file_is_parsed_once(generated, monkeypatch):
    """verify checks a video's boxes and its anchors on the GT it parsed once."""
    parsed = Counter()
    real = surgt.load_yaml

    def counting(path):
        parsed[Path(path).name] += 1
        return real(path)

    monkeypatch.setattr(surgt, "load_yaml", counting)
    assert verify(generated) == []
    n_videos = len(list((generated / "test").glob("case_*/[0-9]*")))
    assert parsed["gt_rectified_0.yaml"] == parsed["gt_rectified_1.yaml"] == n_videos == 3
