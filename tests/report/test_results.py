"""Result files are checked field by field: bad input is a one-line InputError naming the file and field."""

import copy
import json

import pytest

from synthsurg.errors import InputError
from synthsurg.points import score as points_score
from synthsurg.report.results import read_result
from synthsurg.surgt import report as surgt_report

ANCHOR = {"anchor": 0, "init_frame": 0, "first_frame": 1, "fail_2d_frame": None, "fail_3d_frame": None,
          "iou": [1.0, 1.0], "box_left": [[1, 2, 3, 4], None], "box_right": [[1, 2, 3, 4], [1, 2, 3, 4]]}
BOXES = {"schema_version": surgt_report.SCHEMA_VERSION, "tracker": "t", "test": {
    "rob_2d": 1.0, "eao": None, "n_min": 1, "n_max": 2, "eao_curve": [1.0, None],
    "cases": {"case_1": {"rob_2d": 1.0, "videos": {"1": {"rob_2d": 1.0, "keypoints": [
        {"keypoint": 0, "anchors": [ANCHOR]}]}}}}}}
POINTS = {"schema_version": points_score.SCHEMA_VERSION, "source": "tracker lk", "tapvid_thresholds_px": [1, 2],
          "overall": {"aj": 0.5, "n_queries": 3}, "videos": {"case_1/1": {"aj": None}}}

WORST = {"video": "case_1/1", "aj": 0.25, "track": [0], "query_frame": [0], "points_left": [[[1.0, 2.0], None]],
         "occluded_left": [[0, 1]]}


def write(tmp_path, d):
    path = tmp_path / "r.json"
    path.write_text(json.dumps(d))
    return path


def test_good_files_are_read(tmp_path):
    assert read_result(write(tmp_path, BOXES)).label == "t"
    assert read_result(write(tmp_path, POINTS)).label == "lk"
    assert read_result(write(tmp_path, POINTS | {"worst_video": WORST})).data["worst_video"] == WORST


def anchor_of(d):
    return d["test"]["cases"]["case_1"]["videos"]["1"]["keypoints"][0]["anchors"][0]


VIDEO = "test.cases.case_1.videos.1"
ANCHOR_AT = f"{VIDEO}.keypoints[0].anchors[0]"


@pytest.mark.parametrize("change, field", [
    (lambda d: d["test"].__setitem__("eao_curve", ["x"]), "test.eao_curve[0] must be a number or null"),
    (lambda d: d["test"].__setitem__("rob_2d", "1"), "test.rob_2d must be a number or null"),
    (lambda d: d["test"].__setitem__("n_max", None), "test.n_min and n_max must be integers"),
    (lambda d: d["test"]["cases"]["case_1"]["videos"].__setitem__("1", []), f"{VIDEO} must be a mapping"),
    (lambda d: d["test"]["cases"]["case_1"]["videos"]["1"]["keypoints"][0].pop("anchors"),
     f"{VIDEO}.keypoints[0].anchors must be a list"),
    (lambda d: d["test"]["cases"]["case_1"]["videos"]["1"]["keypoints"][0].pop("keypoint"),
     f"{VIDEO}.keypoints[0].keypoint must be an integer"),
    (lambda d: anchor_of(d).pop("first_frame"), f"{ANCHOR_AT}.first_frame must be a frame number or null"),
    (lambda d: anchor_of(d).__setitem__("first_frame", None), f"{ANCHOR_AT}.first_frame must be null exactly"),
    (lambda d: anchor_of(d).pop("box_left"), f"{ANCHOR_AT}.box_left must be a list"),
    (lambda d: anchor_of(d)["box_left"].__setitem__(1, [1, 2, 3]), f"{ANCHOR_AT}.box_left[1] must be null or [u, v"),
    (lambda d: anchor_of(d)["box_right"].pop(), f"{ANCHOR_AT}.box_right must be as long as box_left"),
    (lambda d: d.__setitem__("schema_version", surgt_report.SCHEMA_VERSION - 1), "schema_version 1, expected 2"),
])
def test_a_bad_evaluate_file_names_the_field(tmp_path, change, field):
    d = copy.deepcopy(BOXES)
    change(d)
    with pytest.raises(InputError) as e:
        read_result(write(tmp_path, d))
    assert str(e.value).startswith(f"{tmp_path / 'r.json'}: ") and field in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("change, field", [
    (lambda d: d["videos"].__setitem__("case_1/1", {"aj": "high"}), "videos.case_1/1.aj must be a number or null"),
    (lambda d: d.__setitem__("tapvid_thresholds_px", [1, None]), "tapvid_thresholds_px must be a list of numbers"),
    (lambda d: d.__setitem__("tissue", {"overall": {"aj": [1]}}), "tissue.overall.aj must be a number or null"),
    (lambda d: d.__setitem__("presets", {"case_1/1": 3}), "presets must be a mapping"),
    (lambda d: d.__setitem__("schema_version", 1), "schema_version 1, expected 2 or later"),
    (lambda d: d["worst_video"].__setitem__("video", "case_9/9"), "worst_video.video must be one of the videos"),
    (lambda d: d["worst_video"]["track"].append(1), "worst_video.query_frame must be a list, one entry per"),
    (lambda d: d["worst_video"]["query_frame"].__setitem__(0, -1), "worst_video.query_frame must be frame or"),
    (lambda d: d["worst_video"]["points_left"][0].pop(), "worst_video.points_left and occluded_left must be lists"),
    (lambda d: d["worst_video"]["points_left"][0].__setitem__(1, [1]), "worst_video.points_left[0] must be null or"),
    (lambda d: d["worst_video"]["occluded_left"][0].__setitem__(1, 0.5), "worst_video.occluded_left[0] must be 0 or 1"),
])
def test_a_bad_points_file_names_the_field(tmp_path, change, field):
    d = copy.deepcopy(POINTS) | {"worst_video": copy.deepcopy(WORST)}
    change(d)
    with pytest.raises(InputError, match="r.json: ") as e:
        read_result(write(tmp_path, d))
    assert field in str(e.value) and "\n" not in str(e.value)
