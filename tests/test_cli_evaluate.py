"""`python -m synthsurg evaluate` end to end on a tiny hand-made dataset written by the format code."""

import json
import subprocess
import sys

import pytest

from synthsurg.cli import main
from synthsurg.surgt.toy import moving_gt, write_dataset


def test_oracle_scores_perfectly(tiny_dataset, tmp_path, capsys):
    out = tmp_path / "scores.json"
    assert main(["evaluate", str(tiny_dataset), "--tracker", "oracle", "--json", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())["test"]
    assert (d["rob_2d"], d["acc_2d"], d["rob_3d"], d["eao"], d["err_2d"], d["err_3d"]) == (1, 1, 1, 1, 0, 0)
    assert set(d["cases"]) == {"case_1", "case_2"} and set(d["cases"]["case_1"]["videos"]) == {"1", "2"}
    # frames weighting, by hand: case_1/1 anchors 0 and 10 score 29 + 19 frames; case_1/2 keypoint 0 (3
    # invisible) 29 - 3, keypoint 1 (3 difficult) anchors 0 and 20: (29 - 3) + 9; case_2/1 anchor 5: 24
    assert d["cases"]["case_1"]["n_frames_rob"] == 29 + 19 + 26 + 26 + 9
    assert d["n_frames_rob"] == 29 + 19 + 26 + 26 + 9 + 24
    assert "overall" in capsys.readouterr().out


def test_shifted_oracle_iou_is_w_minus_s_over_w_plus_s(tiny_dataset, tmp_path):
    out = tmp_path / "scores.json"
    assert main(["evaluate", str(tiny_dataset / "config.yaml"), "--tracker", "oracle-shift=3", "--json", str(out),
                 "--quiet"]) == 0
    d = json.loads(out.read_text())["test"]
    assert d["acc_2d"] == pytest.approx((12 - 3) / (12 + 3))  # 12 px boxes shifted 3 px
    assert d["err_2d"] == pytest.approx(3.0) and d["rob_2d"] == 1.0


def test_csrt_tracks_a_translating_texture(tiny_dataset, tmp_path):
    out = tmp_path / "scores.json"
    assert main(["evaluate", str(tiny_dataset), "--tracker", "csrt", "--json", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())["test"]
    assert d["rob_2d"] > 0.8 and d["acc_2d"] > 0.5  # 1 px/frame on strong texture is easy


def test_module_class_tracker_and_crash_report(tiny_dataset, tmp_path, capsys):
    mod = tmp_path / "my_trackers.py"
    mod.write_text("class Boom:\n    def __init__(self, a, b, c, d):\n        pass\n"
                   "    def tracker_update(self, a, b):\n        raise ValueError('kaput')\n")
    sys.path.insert(0, str(tmp_path))
    try:
        out = tmp_path / "s.json"
        code = main(["evaluate", str(tiny_dataset), "--tracker", "my_trackers:Boom", "--json", str(out), "--quiet"])
    finally:
        sys.path.remove(str(tmp_path))
    err = capsys.readouterr().err
    assert code == 3 and "kaput" in err and "scored as failed" in err and "case_1/1" in err
    assert json.loads(out.read_text())["test"]["rob_2d"] == 0.0


def test_unknown_tracker_one_line_exit_2(tiny_dataset):
    r = subprocess.run([sys.executable, "-m", "synthsurg", "evaluate", str(tiny_dataset), "--tracker", "nope"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "unknown tracker 'nope'" in r.stderr


def test_gt_shorter_than_video_is_named(tmp_path, capsys):
    root = write_dataset(tmp_path / "ds", {("case_1", "1"): ([moving_gt(20)], [[0]])}, n_frames=25)
    assert main(["evaluate", str(root), "--tracker", "oracle", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "gt_rectified_0.yaml: ground truth has 20 frames, the video has more (frame 20)" in err


def test_missing_dataset(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path / "nowhere")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_scores_by_event_type(tmp_path):
    gt = moving_gt(40, invisible=range(20, 27))
    root = write_dataset(tmp_path / "ds", {("case_1", "1"): ([gt], [[0]])}, width_px=96)
    events = {"video_id": "case_1_1", "dataset": "SurgT", "anchors": [0], "events": [
        {"type": "i_o", "start_frame": 20, "end_frame": 26},
        {"type": "d", "start_frame": 30, "end_frame": 39}]}
    (root / "test/case_1/1/events_0.json").write_text(json.dumps(events))
    # the same file where the SurgT event annotations keep it
    (tmp_path / "annotations/Test").mkdir(parents=True)
    (tmp_path / "annotations/Test/case_1_1_events.json").write_text(json.dumps(events))
    for where in ([], [str(tmp_path / "annotations")]):
        out = tmp_path / "s.json"
        assert main(["evaluate", str(root), "--tracker", "oracle-hold", "--events", *where, "--json", str(out),
                     "--quiet"]) == 0
        ev = json.loads(out.read_text())["test"]["events"]
        # hidden frames: the holding oracle predicts on all 7, each an excess frame, none a success; no IoU there
        assert ev["i_o"] == {"rob_2d": 0.0, "acc_2d": None, "n_frames_rob": 7, "n_frames_acc": 0,
                             "n_frames_difficult": 0, "n_frames_inside": 7}
        assert ev["d"] == {"rob_2d": 1.0, "acc_2d": 1.0, "n_frames_rob": 10, "n_frames_acc": 10,
                           "n_frames_difficult": 0, "n_frames_inside": 10}
        assert ev["s"]["n_frames_rob"] == 0


def test_an_event_type_whose_frames_are_all_difficult_says_so(tmp_path, capsys):
    """Smoke over frames 10-14, all difficult: no scored frame, and the breakdown names the 5 difficult ones
    rather than a bare "-"; a type with no event says it has none."""
    gt = moving_gt(30, difficult=range(10, 15))
    root = write_dataset(tmp_path / "ds", {("case_1", "1"): ([gt], [[0]])}, width_px=96)
    events = {"events": [{"type": "s", "start_frame": 10, "end_frame": 14}]}
    (root / "test/case_1/1/events_0.json").write_text(json.dumps(events))
    out = tmp_path / "s.json"
    assert main(["evaluate", str(root), "--tracker", "oracle", "--events", "--json", str(out), "--quiet"]) == 0
    ev = json.loads(out.read_text())["test"]["events"]
    assert ev["s"] == {"rob_2d": None, "acc_2d": None, "n_frames_rob": 0, "n_frames_acc": 0, "n_frames_difficult": 5,
                       "n_frames_inside": 5}
    printed = capsys.readouterr().out
    assert "s    all 5 frames difficult: outside the protocol's scores" in printed
    assert "f    no frames inside these events" in printed


def test_an_event_whose_frames_are_hidden_or_only_partly_difficult_is_not_called_empty_or_all_difficult(
        tmp_path, capsys):
    """Hidden over 20-26 (the oracle gives no box there: no excess frame), difficult over 27-29. i_o over
    20-26: 7 frames inside, none scored, none difficult; o over 24-29: 3 hidden and 3 difficult; s over
    27-29: all 3 difficult; an event before the init frame (0) has no frame inside."""
    gt = moving_gt(40, invisible=range(20, 27), difficult=range(27, 30))
    root = write_dataset(tmp_path / "ds", {("case_1", "1"): ([gt], [[0]])}, width_px=96)
    events = {"events": [{"type": "i_o", "start_frame": 20, "end_frame": 26},
                         {"type": "o", "start_frame": 24, "end_frame": 29},
                         {"type": "s", "start_frame": 27, "end_frame": 29},
                         {"type": "f", "start_frame": 0, "end_frame": 0}]}
    (root / "test/case_1/1/events_0.json").write_text(json.dumps(events))
    out = tmp_path / "s.json"
    assert main(["evaluate", str(root), "--tracker", "oracle", "--events", "--json", str(out), "--quiet"]) == 0
    ev = json.loads(out.read_text())["test"]["events"]
    got = {t: (ev[t]["n_frames_rob"], ev[t]["n_frames_difficult"], ev[t]["n_frames_inside"])
           for t in ("i_o", "o", "s", "f")}
    assert got == {"i_o": (0, 0, 7), "o": (0, 3, 6), "s": (0, 3, 3), "f": (0, 0, 0)}
    printed = capsys.readouterr().out
    assert "i_o  no scored frame (0 difficult, 7 not visible or not tracked)" in printed
    assert "o    no scored frame (3 difficult, 3 not visible or not tracked)" in printed
    assert "s    all 3 frames difficult: outside the protocol's scores" in printed
    assert "f    no frames inside these events" in printed


def test_a_copied_dataset_reads_its_own_files(tiny_dataset, tmp_path):
    import shutil

    from synthsurg.format.surgt import read_config

    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    test = [s for s in read_config(copy / "config.yaml").subsets if s.name == "test"][0]
    assert all(str(v.path).startswith(str(copy)) for v in test.videos)


def test_unscorable_videos_are_named_once_and_overall_is_printed_once(tmp_path, capsys):
    n = 30
    root = write_dataset(tmp_path / "ds", {("case_1", "1"): ([moving_gt(n)], [[0]]),
                                           ("case_1", "2"): ([moving_gt(n)], [[]])})
    assert main(["evaluate", str(root), "--tracker", "oracle", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert out.count("overall") == 1
    # (its EAO is the reference's 0.0 of an empty curve, not NaN)
    assert err.strip().splitlines() == ["warning: test/case_1/2 cannot be scored: keypoint 0 has no anchor; its scores "
                                        "are NaN"]
