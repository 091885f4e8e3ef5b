"""SurgT file formats: round trips, the reference's tuple-tagged files, bad input, real calibration."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from synthsurg.errors import InputError
from synthsurg.format.surgt import (
    GTFrame, VideoInfo, config_to_yaml, gt_to_yaml, info_to_yaml, load_yaml, read_calibration, read_config,
    read_gt, read_info, write_calibration,
)
from synthsurg.surgt.toy import rectified_calibration

REAL = Path(__file__).resolve().parent / "real_clip"


def test_gt_round_trip_and_plain_yaml(tmp_path):
    frames = [GTFrame(True, False, (10, 20, 12, 12), (4, 20, 12, 12)), GTFrame(False, False, None, None),
              GTFrame(True, True, (11, 20, 12, 12), (5, 20, 12, 12))]
    p = tmp_path / "gt_rectified_0.yaml"
    p.write_text(gt_to_yaml(frames))
    assert read_gt(p) == frames
    assert yaml.safe_load(p.read_text())[0] == [True, False, [[10, 20, 12, 12], [4, 20, 12, 12]]]


def test_reads_reference_tuple_files_without_unsafe_loader(tmp_path):
    p = tmp_path / "gt.yaml"
    p.write_text(yaml.dump({0: (True, False, ((1, 2, 3, 4), (0, 2, 3, 4))), 1: (False, False, None)}))
    assert "!!python/tuple" in p.read_text()
    assert read_gt(p) == [GTFrame(True, False, (1, 2, 3, 4), (0, 2, 3, 4)), GTFrame(False, False, None, None)]
    p.write_text("0: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(InputError):  # arbitrary objects are refused
        load_yaml(p)


@pytest.mark.parametrize("text, needle", [
    ("", "empty"),
    ("0: [true, false\n", "garbled"),
    ("0: [true, false, [[1, 2, .nan, 4], [1, 2, 3, 4]]]\n", "frame 0: box has NaN"),
    ("0: [true, false, [[1, 2, 3, 4], [1, 2, -3, 4]]]\n", "frame 0: box width and height must be positive"),
    ("0: [true, false, null]\n", "frame 0: visible, not difficult, but no boxes"),
    ("0: [false, false, null]\n2: [false, false, null]\n", "missing frame [1]"),
    ("0: [yes please, false, null]\n", "frame 0"),
])
def test_bad_gt_files_name_file_and_frame(tmp_path, text, needle):
    p = tmp_path / "gt_rectified_0.yaml"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        read_gt(p)
    assert str(p) in str(e.value) and needle in str(e.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(InputError, match="info.yaml: file not found"):
        read_info(tmp_path / "info.yaml")


def test_info_round_trip_and_validation(tmp_path):
    info = VideoInfo("vertical", 360, 288, "video.mp4", ("gt_rectified_0.yaml", "gt_rectified_1.yaml"))
    p = tmp_path / "info.yaml"
    p.write_text(info_to_yaml(info))
    assert read_info(p) == info
    p.write_text("video_stack: diagonal\nresolution: {width: 2, height: 2}\nname_video: v\nname_ground_truth: [g]\n")
    with pytest.raises(InputError, match="video_stack"):
        read_info(p)
    p.write_text("video_stack: vertical\nname_video: v\nname_ground_truth: [g]\n")
    with pytest.raises(InputError, match="resolution"):
        read_info(p)


def test_calibration_round_trip_reference_reading(tmp_path):
    import cv2 as cv

    c = rectified_calibration(64, 48)
    p = tmp_path / "calibration.yaml"
    write_calibration(p, c)
    back = read_calibration(p)
    for name in ("m1", "d1", "m2", "d2", "r", "t"):
        assert np.array_equal(getattr(back, name), getattr(c, name))
    # the reference reads T and D as `.mat()[0]`: they must be row matrices
    fs = cv.FileStorage(str(p), cv.FILE_STORAGE_READ)
    assert list(fs.getNode("T").mat()[0]) == [-5.0, 0.0, 0.0] and fs.getNode("D1").mat()[0].shape == (5,)
    fs.release()


def test_real_clip_calibration_reads():
    c = read_calibration(REAL / "calibration.yaml")
    assert c.t == pytest.approx([-4.14339018, -0.0238197036, -0.00190685259], rel=1e-6)
    assert c.m1[0, 0] == pytest.approx(1035.30811, rel=1e-6) and c.d1.shape == (5,)


def test_garbled_calibration(tmp_path):
    p = tmp_path / "calibration.yaml"
    p.write_text("%YAML:1.0\n---\nR: [1, 2\n")
    with pytest.raises(InputError, match="calibration.yaml"):
        read_calibration(p)
    p.write_text("%YAML:1.0\n---\nfoo: 1\n")
    with pytest.raises(InputError, match="missing matrix"):
        read_calibration(p)


def test_config_round_trip_layout(tmp_path):
    text = config_to_yaml(str(tmp_path), {"test": {
        "N_min": 3, "N_max": 40, "anchors": {"case_1": {"1": [[0, 50]], "2": [[0], [10]]}},
        "files": {"case_1": {"1": ["info.yaml"], "2": ["info.yaml"]}}}})
    p = tmp_path / "config.yaml"
    p.write_text(text)
    raw = yaml.safe_load(text)
    assert raw["validation"]["is_to_evaluate"] is False and raw["test"]["is_to_download"] is False
    assert raw["results"] == {"n_misses_allowed": 10, "iou_threshold": 0.1, "err_3d_threshold": 100.0}
    cfg = read_config(p)
    test = [s for s in cfg.subsets if s.name == "test"][0]
    assert (test.n_min, test.n_max) == (3, 40)
    assert [(v.case, v.video, v.anchors) for v in test.videos] == [("case_1", "1", ((0, 50),)),
                                                                   ("case_1", "2", ((0,), (10,)))]
    assert test.videos[0].path == tmp_path / "test" / "case_1" / "1"


def test_config_missing_field_is_named(tmp_path):
    p = tmp_path / "config.yaml"
    p.write_text("is_to_rectify: true\nresults: {n_misses_allowed: 10, iou_threshold: 0.1}\n")
    with pytest.raises(InputError, match="results.err_3d_threshold"):
        read_config(p)


REFERENCE_CONFIG = """\
is_to_rectify: True # Set to `False` if the videos are already rectified.
results:
    n_misses_allowed: 10
    iou_threshold: 0.1
    err_3d_threshold: 100 # [mm]
validation:
    is_to_download: True
    is_to_evaluate: True
    dir: "data"
    subdir: "validation"
    N_min: 150
    N_max: 829
    anchors: {"case_1":
               {
                 "1": [[0,50,100,150,200,250]], # One list of anchors [] per bounding-box
                 "2": [[0,50,100]],
               },
            "case_3":
               {
                 "4": [[0,166,200,256,300,350,400,450,550,750]],
               }
           }
    cases: {"case_1":
               {
                   "1":
                    {
                        "info.yaml": "https://imperialcollegelondon.box.com/shared/static/a.yaml",
                        "gt_rectified_0.yaml": "https://imperialcollegelondon.box.com/shared/static/b.yaml",
                        "video.mp4": "https://imperialcollegelondon.box.com/shared/static/c.mp4"
                    },
                   "2":
                    {
                        "info.yaml": "https://imperialcollegelondon.box.com/shared/static/d.yaml",
                    }
               },
            "case_3":
               {
                   "4":
                    {
                        "video.avi": "https://imperialcollegelondon.box.com/shared/static/e.avi"
                   }
               }
           }
test:
    is_to_download: False
    is_to_evaluate: False
    dir: "data"
    subdir: "test"
    N_min: None
    N_max: None
    anchors: {"case_1": None,
              "case_2": None,
           }
    cases: {"case_1": None, # Links hidden until the challenge's end
            "case_2": None, # Links hidden until the challenge's end
           }
"""


def test_reads_the_reference_config_layout(tmp_path):
    """The layout of Cartucho/SurgT_benchmarking's config.yaml (shortened): video ids as keys, download links
    as the file entries (not used here), and the test subset's placeholders `None` (a YAML string)."""
    p = tmp_path / "config.yaml"
    p.write_text(REFERENCE_CONFIG)
    cfg = read_config(p)
    validation, test = cfg.subsets
    assert (validation.n_min, validation.n_max, validation.is_to_evaluate) == (150, 829, True)
    assert [(v.case, v.video, len(v.anchors[0])) for v in validation.videos] == [
        ("case_1", "1", 6), ("case_1", "2", 3), ("case_3", "4", 10)]
    assert validation.videos[0].path == tmp_path / "data" / "validation" / "case_1" / "1"
    assert (test.name, test.videos, test.is_to_evaluate) == ("test", (), False)
    p.write_text(REFERENCE_CONFIG.replace('"case_1": None, # Links', '"case_1": {"1": {}}, # Links'))
    with pytest.raises(InputError, match=r"test.anchors.case_1.1: missing"):
        read_config(p)  # a published video needs its anchors
