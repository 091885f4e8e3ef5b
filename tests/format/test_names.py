"""Names read from data files are single path components, manifest paths lie inside the dataset, and
preview writes only inside --out."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from synthsurg.errors import InputError
from synthsurg.format.names import checked_name, checked_relative, is_name, is_within
from synthsurg.format.surgt import (DatasetConfig, ResultsConfig, Subset, VideoEntry, VideoInfo, config_to_yaml,
                                    info_to_yaml, read_config, read_info)
from synthsurg.verify import read_manifest

BAD_NAMES = ["../x", "/abs", "a/b", "", "..", ".", "a\\b", "a\0b"]


def test_is_name():
    assert all(is_name(n) for n in ("video.mp4", "gt_rectified_0.yaml", "case_1", "1", "a..b", ".hidden"))
    assert not any(is_name(n) for n in [*BAD_NAMES, None, 1, ["a"]])
    with pytest.raises(InputError, match=r"^F: field '\.\./x' is not a file name$"):
        checked_name("../x", "F", "field", "a file name")


def _info(tmp_path: Path, **fields) -> Path:
    p = tmp_path / "info.yaml"
    d = yaml.safe_load(info_to_yaml(VideoInfo("horizontal", 64, 48, "video.mp4", ("gt_rectified_0.yaml",))))
    p.write_text(yaml.safe_dump({**d, **fields}))
    return p


@pytest.mark.parametrize("bad", BAD_NAMES)
@pytest.mark.parametrize("field, value", [
    ("name_video", lambda b: b),
    ("name_ground_truth[0]", lambda b: [b]),
    ("name_ground_truth[1]", lambda b: ["gt_rectified_0.yaml", b]),
    ("name_ground_truth[0]", lambda b: b),  # a single name as a string
])
def test_info_names(tmp_path, bad, field, value):
    p = _info(tmp_path, **{field.split("[")[0]: value(bad)})
    with pytest.raises(InputError) as e:
        read_info(p)
    assert str(e.value) == f"{p}: {field} {bad!r} is not a file name inside the video folder"


def _config(tmp_path: Path, subdir: str = "test", case="case_1", video="1") -> Path:
    text = config_to_yaml(str(tmp_path), {"test": {"subdir": subdir, "anchors": {case: {video: [[0]]}},
                                                   "files": {case: {video: ["info.yaml"]}}}})
    p = tmp_path / "config.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("bad", ["../x", "/abs", "", "..", "a/../../x", "a\\b", "a\0b", "link"])
def test_config_subdir_outside_is_refused(tmp_path, bad):
    (tmp_path / "link").symlink_to(tmp_path.parent)
    p = _config(tmp_path, subdir=bad)
    with pytest.raises(InputError) as e:
        read_config(p)
    assert str(e.value) == f"{p}: test.subdir {bad!r} is not a folder inside the data folder"


@pytest.mark.parametrize("subdir, folder", [(".", ""), ("test", "test"), ("a/b", "a/b"), ("a/../test", "test"),
                                            ("./test/", "test")])
def test_config_subdir_inside_is_read(tmp_path, subdir, folder):
    """The reference tool accepts any subdir; `.` (the videos straight in the data folder) stays inside."""
    [test] = [s for s in read_config(_config(tmp_path, subdir=subdir)).subsets if s.name == "test"]
    assert test.videos[0].path.resolve() == (tmp_path / folder / "case_1" / "1").resolve()


def test_config_subdir_dot_with_an_absolute_dir_elsewhere(tmp_path):
    """An absolute `dir` holding the case, and a config in another folder: `.` resolves in `dir`, since the
    config's own folder holds no case_1."""
    data, conf = tmp_path / "data", tmp_path / "conf"
    (data / "case_1" / "1").mkdir(parents=True)
    conf.mkdir()
    p = conf / "config.yaml"
    p.write_text(_config(data, subdir=".").read_text())
    [test] = [s for s in read_config(p).subsets if s.name == "test"]
    assert test.videos[0].path.resolve() == (data / "case_1" / "1").resolve()


@pytest.mark.parametrize("bad", BAD_NAMES)
@pytest.mark.parametrize("field, kw, what", [
    ("test.cases key", "case", "a case folder name"),
    ("test.cases.case_1 key", "video", "a video folder name"),
])
def test_config_names(tmp_path, bad, field, kw, what):
    p = _config(tmp_path, **{kw: bad})
    with pytest.raises(InputError) as e:
        read_config(p)
    assert str(e.value) == f"{p}: {field} {bad!r} is not {what}"


def test_config_integer_video_ids_and_keys_of_either_kind(tmp_path):
    """The reference's video ids may be written `1:` (an integer key); anchors may use '1'."""
    p = tmp_path / "config.yaml"
    d = yaml.safe_load(_config(tmp_path).read_text())
    d["test"]["cases"] = {"case_1": {1: {"info.yaml": "case_1/1/info.yaml"}}}
    p.write_text(yaml.safe_dump(d))
    [test] = [s for s in read_config(p).subsets if s.name == "test"]
    assert [(v.case, v.video, v.anchors) for v in test.videos] == [("case_1", "1", ((0,),))]
    assert test.videos[0].path == tmp_path / "test" / "case_1" / "1"
    d["test"]["cases"] = {"case_1": {True: None}}  # `yes:` in YAML 1.1
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(InputError, match=r"test.cases.case_1 key True is not a video folder name"):
        read_config(p)


@pytest.mark.parametrize("bad", ["../x", "/abs", "", ".", "a/../../x", "a\0b", "a\\..\\x"])
def test_manifest_paths_outside_are_refused(tmp_path, bad):
    p = tmp_path / "manifest.json"
    p.write_text(json.dumps({"files": {bad: "0" * 64}}))
    with pytest.raises(InputError) as e:
        read_manifest(p)
    assert str(e.value) == f"{p}: files key {bad!r} is not a relative path inside {tmp_path}"


def test_manifest_paths_inside_are_read(tmp_path):
    p = tmp_path / "manifest.json"
    p.write_text(json.dumps({"files": {"config.yaml": "0" * 64, "test/case_1/1/video.mp4": "a" * 64,
                                       "test/../spec.yaml": "b" * 64}}))
    assert read_manifest(p) == {tmp_path / "config.yaml": "0" * 64, tmp_path / "test/case_1/1/video.mp4": "a" * 64,
                                tmp_path / "test/../spec.yaml": "b" * 64}


def test_a_link_out_of_the_dataset_is_outside(tmp_path):
    (tmp_path / "ds").mkdir()
    (tmp_path / "ds" / "out").symlink_to(tmp_path)
    assert is_within(tmp_path / "ds" / "a" / "b", tmp_path / "ds")
    assert not is_within(tmp_path / "ds" / "out" / "x", tmp_path / "ds")
    with pytest.raises(InputError, match="is not a relative path inside"):
        checked_relative("out/x", tmp_path / "ds", "manifest.json", "files key")


# ------------------------------------------------------------------------------------------------
# preview --out


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def test_preview_writes_inside_out(tiny_dataset, tmp_path, capsys):
    from synthsurg.cli import main

    before = _files(tiny_dataset)
    out = tmp_path / "previews"
    assert main(["preview", str(tiny_dataset), "--out", str(out)]) == 0
    assert _files(tiny_dataset) == before  # nothing written into the dataset
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.*"))
    assert written == [f"test/{c}/{v}/{f}" for c, v in (("case_1", "1"), ("case_1", "2"), ("case_2", "1"))
                       for f in ("preview.gif", "preview_sheet.png")]


def test_preview_refuses_names_that_escape_out(tiny_dataset, tmp_path, capsys, monkeypatch):
    """read_config already refuses such names; the write site checks again, whatever config it is given."""
    import synthsurg.format.surgt as surgt
    from synthsurg.cli import main

    config = read_config(tiny_dataset / "config.yaml")
    v = config.subsets[-1].videos[0]
    evil = DatasetConfig(config.path, config.is_to_rectify, ResultsConfig(), (
        Subset("test", 1, 10, True, (VideoEntry("..", "..", v.path, v.anchors),)),))
    monkeypatch.setattr(surgt, "read_config", lambda path: evil)
    out = tmp_path / "a" / "previews"
    before = _files(tmp_path)
    assert main(["preview", str(tiny_dataset), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "test video ../.. would be previewed outside --out" in err
    assert _files(tmp_path) == before


def test_preview_of_a_config_with_a_bad_name_exits_2(tiny_dataset, tmp_path, capsys):
    from synthsurg.cli import main

    p = tiny_dataset / "config.yaml"
    d = yaml.safe_load(p.read_text())
    d["test"]["cases"]["../../escape"] = d["test"]["cases"].pop("case_2")
    d["test"]["anchors"]["../../escape"] = d["test"]["anchors"].pop("case_2")
    p.write_text(yaml.safe_dump(d))
    before = _files(tmp_path)
    assert main(["preview", str(tiny_dataset), "--out", str(tmp_path / "previews")]) == 2
    assert "test.cases key '../../escape' is not a case folder name" in capsys.readouterr().err
    assert _files(tmp_path) == before
