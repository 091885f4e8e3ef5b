"""The example plug-in trackers run through `evaluate` and `points` as a user's would, and on a texture
translating by whole pixels they recover the motion (template matching exactly, Lucas-Kanade within a pixel)."""

import json

from synthsurg.cli import main
from tests.points.toy_tracks import write_toy_points


def test_box_tracker_example_through_evaluate(tmp_path):
    toy = write_toy_points(tmp_path / "ds", n=30, videos=(("case_1", "1"), ("case_1", "2"), ("case_2", "1")))
    out = tmp_path / "scores.json"
    assert main(["evaluate", str(toy), "--tracker", "examples.box_tracker:BoxTracker", "--json", str(out),
                 "--quiet"]) == 0
    d = json.loads(out.read_text())["test"]
    # the template is found at the true integer shift in every frame of both views: the oracle's scores
    assert (d["rob_2d"], d["acc_2d"], d["err_2d"], d["rob_3d"], d["err_3d"]) == (1, 1, 0, 1, 0)


def test_point_tracker_example_through_points(tmp_path):
    toy = write_toy_points(tmp_path / "ds", n=24)
    out = tmp_path / "points.json"
    assert main(["points", str(toy), "--tracker", "examples.point_tracker:PointTracker", "--native-px", "--json",
                 str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())
    assert d["tracker_errors"] == [] and d["overall"]["n_queries"] == 4
    assert d["overall"]["pts_within_1"] == 1.0 and d["overall"]["oa"] == 1.0  # within a pixel, never lost
    assert d["overall"]["stir_2d_identity"] == 1.0
