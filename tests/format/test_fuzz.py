"""Fuzzing the readers: every file kind they accept, made valid by the repo's own writers, then emptied,
truncated to half its bytes (cut inside a line), and given wrong-typed values (each top-level value of a
YAML or JSON file replaced by a list, an int, a string or null, where that is another type; the whole
document likewise; each matrix of calibration.yaml; each cell of a gt_exact row; each array of an .npz).
Every reader must answer with an InputError: one line, naming the file. The same errors are driven
through the CLI too (`main`, and a few in a subprocess): exit code 2, exactly one line on stderr.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
import yaml

from synthsurg.errors import InputError
from synthsurg.files import NpzStream
from synthsurg.format.dense import DenseReader, FRAME_ARRAYS, header, member
from synthsurg.format.events import read_events
from synthsurg.format.gt_exact import read_exact
from synthsurg.format.surgt import (VideoInfo, config_to_yaml, dump_yaml, gt_to_yaml, info_to_yaml, read_calibration,
                                    read_config, read_gt, read_info, write_calibration)
from synthsurg.format.tracks import read_tracks
from synthsurg.spec import load_plan
from synthsurg.surgt.toy import moving_gt, rectified_calibration
from synthsurg.verify import read_manifest

WRONG = {"list": [1, 2], "int": 5, "string": "x", "null": None}  # what a value is replaced by
CELLS = ("x", "null", "[1; 2]")  # what a CSV cell is replaced by (none a number, a reason or empty)


def _read_dense(folder: Path) -> None:
    with DenseReader(folder) as d:
        for f in range(len(d)):
            d[f]


# kind -> (file name, how its reader reads it from the path, its format)
KINDS: dict[str, tuple[str, Callable[[Path], Any], str]] = {
    "info": ("info.yaml", read_info, "yaml"),
    "calibration": ("calibration.yaml", read_calibration, "opencv"),
    "gt": ("gt_rectified_0.yaml", read_gt, "yaml"),
    "config": ("config.yaml", read_config, "yaml"),
    "events": ("events_0.json", read_events, "json"),
    "manifest": ("manifest.json", read_manifest, "json"),
    "spec": ("preset.yaml", lambda p: load_plan(str(p)), "yaml"),
    "spec_mix": ("mix.yaml", lambda p: load_plan(str(p)), "yaml"),
    "gt_exact": ("gt_exact_0.csv", read_exact, "csv"),
    "tracks": ("tracks.npz", lambda p: read_tracks(p.parent), "npz"),
    "dense": ("dense.npz", lambda p: _read_dense(p.parent), "npz"),
}
# top-level fields a reader does not read (informational): a wrong value there may be accepted
IGNORED = {"manifest": {"synthsurg", "python", "packages", "run", "eao_window", "videos"}}
ALSO_VALID = {("info", "name_ground_truth", "string")}  # one GT file may be named by a string
N_DENSE_FRAMES = 2  # dense.npz is cut down to its first frames (the fuzz rewrites it many times)


@pytest.fixture(scope="module")
def valid(generated, tmp_path_factory) -> dict[str, Path]:
    """One valid file of each kind: the SurgT files written here with the format's writers, the sidecars
    and manifest copied from the shared generated dataset."""
    root = tmp_path_factory.mktemp("valid")
    video = generated / "test" / "case_1" / "1"
    out = {}

    def place(kind: str) -> Path:
        (root / kind).mkdir()
        out[kind] = root / kind / KINDS[kind][0]
        return out[kind]

    place("info").write_text(info_to_yaml(VideoInfo("horizontal", 64, 48, "video.mp4",
                                                    ("gt_rectified_0.yaml", "gt_rectified_1.yaml"))))
    write_calibration(place("calibration"), rectified_calibration(64, 48))
    place("gt").write_text(gt_to_yaml(moving_gt(12, invisible=[5, 6], difficult=[8])))
    place("config").write_text(config_to_yaml(str(root / "config"), {"test": {
        "N_min": 3, "N_max": 40, "anchors": {"case_1": {"1": [[0, 5]], "2": [[0], [10]]}},
        "files": {"case_1": {"1": ["info.yaml"], "2": ["info.yaml"]}}}}))
    for kind in ("events", "gt_exact", "tracks"):
        shutil.copy(video / KINDS[kind][0], place(kind))
    # the manifest beside the files it lists (its paths must lie inside its folder)
    shutil.copy(generated / "manifest.json", place("manifest"))
    spec = yaml.safe_load((generated / "spec.yaml").read_text())["case_1"]
    place("spec").write_text(dump_yaml(spec))
    place("spec_mix").write_text(dump_yaml({"mix": ["default", "beating-heart"], "max_width_px": 200,
                                            "video": {"n_frames": 20}}))
    with DenseReader(video) as d, NpzStream(place("dense")) as z:
        z.write(header(d.focal_baseline_px_mm, N_DENSE_FRAMES, d.width_px, d.height_px))
        for f in range(N_DENSE_FRAMES):
            frame = d[f]
            z.write({member(name, f): getattr(frame, name) for name in FRAME_ARRAYS})
    for kind, path in out.items():
        KINDS[kind][1](path)  # each starting file is read without complaint
    return out


def _corrupt(tmp_path: Path, valid: dict[str, Path], kind: str, data: bytes) -> Path:
    folder = tmp_path / kind
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / KINDS[kind][0]
    p.write_bytes(data)
    return p


def _assert_refused(kind: str, path: Path, what: str, ignorable: bool = False) -> None:
    try:
        KINDS[kind][1](path)
    except InputError as e:
        msg = str(e)
        assert "\n" not in msg and "\r" not in msg, f"{kind} {what}: a message of several lines: {msg!r}"
        assert str(path) in msg, f"{kind} {what}: the message does not name the file: {msg!r}"
        return
    if not ignorable:
        pytest.fail(f"{kind} {what}: accepted")


def _json_type(value: Any) -> str:
    return {bool: "bool", int: "number", float: "number", str: "string", list: "list", dict: "mapping",
            type(None): "null"}[type(value)]


def _dump(fmt: str, value: Any) -> bytes:
    text = json.dumps(value, indent=1) if fmt == "json" else yaml.safe_dump(value, sort_keys=False)
    return text.encode()


def _load(fmt: str, data: bytes) -> Any:
    return json.loads(data) if fmt == "json" else yaml.safe_load(data)


@pytest.mark.parametrize("kind", list(KINDS))
def test_empty(valid, tmp_path, kind):
    _assert_refused(kind, _corrupt(tmp_path, valid, kind, b""), "empty")


@pytest.mark.parametrize("kind", list(KINDS))
def test_truncated_to_half(valid, tmp_path, kind):
    data = valid[kind].read_bytes()
    cut = len(data) // 2
    if data[cut - 1:cut] == b"\n":  # a line-based file cut between lines reads as a shorter one (the GT's
        cut += 1                    # length is checked against the video's by the protocol): cut in a line
    start = data.find(b"\n", cut) + 1
    end = data.find(b"\n", start)
    line = data[start:end if end >= 0 else None]
    if KINDS[kind][2] == "yaml" and start and b":" in line and not line.lstrip().startswith(b"-"):
        # a mapping cut inside a value can still read as a shorter valid one (7.0 cut to 7, all later keys
        # at their defaults): cut after the next line's key's first character instead ("7: [..." to "7",
        # not "7:", which is a valid key with a null value), where no ':' follows
        cut = start + len(line) - len(line.lstrip()) + 1
    _assert_refused(kind, _corrupt(tmp_path, valid, kind, data[:cut]), "truncated")


@pytest.mark.parametrize("kind", [k for k, v in KINDS.items() if v[2] in ("yaml", "json")])
@pytest.mark.parametrize("wrong", list(WRONG))
def test_wrong_typed_values(valid, tmp_path, kind, wrong):
    fmt = KINDS[kind][2]
    doc = _load(fmt, valid[kind].read_bytes())
    assert isinstance(doc, dict)
    _assert_refused(kind, _corrupt(tmp_path, valid, kind, _dump(fmt, WRONG[wrong])), f"document {wrong}")
    for key in doc:
        if _json_type(doc[key]) == _json_type(WRONG[wrong]) or (kind, key, wrong) in ALSO_VALID:
            continue  # not a wrong type: a string for a string, a list for a list
        p = _corrupt(tmp_path / str(key), valid, kind, _dump(fmt, {**doc, key: WRONG[wrong]}))
        _assert_refused(kind, p, f"{key} {wrong}", ignorable=key in IGNORED.get(kind, ()))


@pytest.mark.parametrize("wrong", list(WRONG))
def test_wrong_typed_calibration_matrices(valid, tmp_path, wrong):
    """calibration.yaml is OpenCV's YAML (`%YAML 1.2`, !!opencv-matrix): each matrix's block replaced."""
    text = valid["calibration"].read_text()
    header_, *blocks = re.split(r"(?m)^(?=[A-Z][A-Za-z0-9]*:)", text)
    assert [b.split(":")[0] for b in blocks] == ["R", "T", "M1", "D1", "M2", "D2"]
    value = yaml.safe_dump(WRONG[wrong], default_flow_style=True).strip().removesuffix("...").strip()
    _assert_refused("calibration", _corrupt(tmp_path, valid, "calibration", f"{header_}{value}\n".encode()),
                    f"document {wrong}")
    for i, b in enumerate(blocks):
        name = b.split(":")[0]
        new = header_ + "".join(blocks[:i]) + f"{name}: {value}\n" + "".join(blocks[i + 1:])
        _assert_refused("calibration", _corrupt(tmp_path / name, valid, "calibration", new.encode()),
                        f"{name} {wrong}")


@pytest.mark.parametrize("cell", CELLS)
def test_wrong_typed_csv_cells(valid, tmp_path, cell):
    lines = valid["gt_exact"].read_text().splitlines(keepends=True)
    for row in (2, len(lines) - 1):  # the first and the last frame
        cells = lines[row].rstrip("\n").split(",")
        for j in range(len(cells)):
            new = lines[:row] + [",".join([*cells[:j], cell, *cells[j + 1:]]) + "\n"] + lines[row + 1:]
            p = _corrupt(tmp_path / f"{row}_{j}", valid, "gt_exact", "".join(new).encode())
            _assert_refused("gt_exact", p, f"line {row + 1} cell {j} = {cell!r}")
    for row in (0, 1):  # the material point's comment, the header
        new = lines[:row] + [cell + "\n"] + lines[row + 1:]
        _assert_refused("gt_exact", _corrupt(tmp_path / str(row), valid, "gt_exact", "".join(new).encode()),
                        f"line {row + 1} = {cell!r}")


NPZ_WRONG = {"string": np.array(["x"]), "int": np.array(5), "list": np.zeros(2), "missing": None}


@pytest.mark.parametrize("kind", ["tracks", "dense"])
@pytest.mark.parametrize("wrong", list(NPZ_WRONG))
def test_wrong_typed_arrays(valid, tmp_path, kind, wrong):
    with np.load(valid[kind]) as z:
        arrays = {name: z[name] for name in z.files}
    names = [n for n in arrays if kind == "tracks" or not n[-1].isdigit() or n.endswith(f"_{N_DENSE_FRAMES - 1:06d}")]
    for name in names:  # tracks: every array; dense: the header and the last frame's arrays
        p = tmp_path / name / KINDS[kind][0]
        p.parent.mkdir()
        with NpzStream(p) as out:
            out.write({n: (NPZ_WRONG[wrong] if n == name else a) for n, a in arrays.items()
                       if not (n == name and NPZ_WRONG[wrong] is None)})
        _assert_refused(kind, p, f"{name} {wrong}")


# ------------------------------------------------------------------------------------------------
# through the CLI: exit 2, one line on stderr (in this process: `main`; and a few in a subprocess)


def _main(capsys, *args: str) -> tuple[int, str]:
    from synthsurg.cli import main

    capsys.readouterr()
    code = main(list(args))
    return code, capsys.readouterr().err


def _cli(*args: str) -> tuple[int, str]:
    r = subprocess.run([sys.executable, "-m", "synthsurg", *args], capture_output=True, text=True, timeout=120)
    return r.returncode, r.stderr


def _assert_one_line_exit_2(result: tuple[int, str], needle: str) -> None:
    code, err = result
    assert code == 2, (code, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], err
    assert "Traceback" not in err


def _small_dataset(root: Path) -> Path:
    """A SurgT dataset of one video without its video.mp4 (the errors come before it is opened)."""
    folder = root / "test" / "case_1" / "1"
    folder.mkdir(parents=True)
    folder.joinpath("info.yaml").write_text(info_to_yaml(VideoInfo("horizontal", 64, 48, "video.mp4",
                                                                   ("gt_rectified_0.yaml",))))
    write_calibration(folder / "calibration.yaml", rectified_calibration(64, 48))
    folder.joinpath("gt_rectified_0.yaml").write_text(gt_to_yaml(moving_gt(12)))
    root.joinpath("config.yaml").write_text(config_to_yaml(str(root), {"test": {
        "N_min": 1, "N_max": 10, "anchors": {"case_1": {"1": [[0]]}}, "files": {"case_1": {"1": ["info.yaml"]}}}}))
    return root


def _edit_yaml(path: Path, keys: list[str], value: Any) -> None:
    doc = yaml.safe_load(path.read_text())
    node = doc
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    path.write_text(yaml.safe_dump(doc))


def _replace_matrix(path: Path, name: str, value: str) -> None:
    path.write_text(re.sub(rf"(?m)^{name}: !!opencv-matrix\n(^ .*\n)*", f"{name}: {value}\n", path.read_text()))


BAD_DATASETS = {  # name -> (change, what the error says)
    "cases list": (lambda ds: _edit_yaml(ds / "config.yaml", ["test", "cases"], [1, 2]),
                   "test.cases must be a mapping"),
    "cases int": (lambda ds: _edit_yaml(ds / "config.yaml", ["test", "cases"], 5), "test.cases must be a mapping"),
    "anchors list": (lambda ds: _edit_yaml(ds / "config.yaml", ["test", "anchors"], [1]),
                     "test.anchors must be a mapping"),
    "subset list": (lambda ds: _edit_yaml(ds / "config.yaml", ["test"], [1, 2]), "test must be a mapping"),
    "name_video": (lambda ds: _edit_yaml(ds / "test/case_1/1/info.yaml", ["name_video"], "../../etc/passwd"),
                   "name_video '../../etc/passwd' is not a file name inside the video folder"),
    "R int": (lambda ds: _replace_matrix(ds / "test/case_1/1/calibration.yaml", "R", "5"), "R is not an OpenCV matrix"),
    "D1 list": (lambda ds: _replace_matrix(ds / "test/case_1/1/calibration.yaml", "D1", "[1, 2]"),
                "D1 is not an OpenCV matrix"),
    "gt garbled": (lambda ds: (ds / "test/case_1/1/gt_rectified_0.yaml").write_text("0: [true, false, [[1, 2, 3, 4]"),
                   "garbled YAML"),
}
BAD_MANIFESTS = {
    "list": ("[1, 2]", "expected a JSON object"),
    "files list": ('{"files": [1]}', "files must be an object"),
    "digest int": ('{"files": {"config.yaml": 5}}', "must be a sha256"),
    "outside": ('{"files": {"../outside.txt": "' + "0" * 64 + '"}}',
                "files key '../outside.txt' is not a relative path inside"),
    "absolute": ('{"files": {"/etc/passwd": "' + "0" * 64 + '"}}',
                 "files key '/etc/passwd' is not a relative path inside"),
    "garbled": ('{"files": {', "not a readable JSON file"),
}
BAD_PRESETS = {
    "list": ("[1, 2]\n", "a preset must be a mapping"),
    "section int": ("video: 5\n", "video must be a mapping"),
    "mix string": ("mix: default\n", "mix must be a list of preset names"),
    "range list": ("video: {width_px: [1, 2, 3]}\n", "video.width_px"),
    "garbled": ("video: {width_px: 64\n", "garbled YAML"),
}


@pytest.mark.parametrize("name", list(BAD_DATASETS))
def test_cli_evaluate_bad_input(tmp_path, capsys, name):
    change, needle = BAD_DATASETS[name]
    ds = _small_dataset(tmp_path / "ds")
    change(ds)
    _assert_one_line_exit_2(_main(capsys, "evaluate", str(ds), "--quiet"), needle)


@pytest.mark.parametrize("name", list(BAD_MANIFESTS))
def test_cli_verify_bad_manifest(tmp_path, capsys, name):
    text, needle = BAD_MANIFESTS[name]
    ds = _small_dataset(tmp_path / "ds")
    (ds / "manifest.json").write_text(text)
    _assert_one_line_exit_2(_main(capsys, "verify", str(ds)), needle)


@pytest.mark.parametrize("name", list(BAD_PRESETS))
def test_cli_generate_bad_preset(tmp_path, capsys, name):
    text, needle = BAD_PRESETS[name]
    p = tmp_path / "BAD.yaml"
    p.write_text(text)
    code, err = _main(capsys, "generate", "--preset", str(p), "--n", "1", "--out", str(tmp_path / "out"), "--quiet")
    _assert_one_line_exit_2((code, err), needle)
    assert str(p) in err and not (tmp_path / "out").exists()


def test_cli_in_a_subprocess_exits_2_with_one_line(tmp_path):
    """No traceback, nothing else on stderr (OpenCV, tqdm), the exit status as a shell sees it."""
    ds = _small_dataset(tmp_path / "ds")
    BAD_DATASETS["cases list"][0](ds)
    _assert_one_line_exit_2(_cli("evaluate", str(ds)), BAD_DATASETS["cases list"][1])
    ds = _small_dataset(tmp_path / "ds2")
    BAD_DATASETS["R int"][0](ds)
    _assert_one_line_exit_2(_cli("evaluate", str(ds)), BAD_DATASETS["R int"][1])
    calibration = ds / "test/case_1/1/calibration.yaml"
    text = calibration.read_bytes()
    calibration.write_bytes(text[:len(text) // 2])  # OpenCV's parser must not print its own complaint
    _assert_one_line_exit_2(_cli("evaluate", str(ds)), "garbled OpenCV FileStorage file")
    (ds / "manifest.json").write_text(BAD_MANIFESTS["outside"][0])
    _assert_one_line_exit_2(_cli("verify", str(ds)), BAD_MANIFESTS["outside"][1])
    p = tmp_path / "BAD.yaml"
    p.write_text(BAD_PRESETS["section int"][0])
    _assert_one_line_exit_2(_cli("generate", "--preset", str(p), "--n", "1", "--out", str(tmp_path / "out")),
                            BAD_PRESETS["section int"][1])
