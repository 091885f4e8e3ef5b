"""`python -m synthsurg export`: each format read back with a reader written here from the format's
published description (not with the writer's helpers), against tracks.npz and a rectification of the
raw video done here with cv2 from calibration.yaml."""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from synthsurg.cli import main

W, H, T, N = 160, 128, 24, 64  # the `generated` fixture's videos
NAMES = ["case_1_1", "case_1_2", "case_2_1"]  # points' CASE/VIDEO
FOLDERS = {"case_1_1": "case_1/1", "case_1_2": "case_1/2", "case_2_1": "case_2/1"}


# --- independent references: tracks.npz, calibration.yaml, the raw video ---------------------------------


def tracks(generated: Path, name: str) -> dict:
    with np.load(generated / "test" / FOLDERS[name] / "tracks.npz") as z:
        return {k: z[k] for k in z.files}


def calibration(generated: Path, name: str) -> dict:
    fs = cv2.FileStorage(str(generated / "test" / FOLDERS[name] / "calibration.yaml"), cv2.FILE_STORAGE_READ)
    out = {k: fs.getNode(k).mat().astype(np.float64) for k in ("M1", "D1", "M2", "D2", "R", "T")}
    fs.release()
    return out


def rectification(c: dict):
    """cv2.stereoRectify as the SurgT tool calls it (zero disparity, alpha 0)."""
    r1, r2, p1, p2, *_ = cv2.stereoRectify(c["M1"], c["D1"], c["M2"], c["D2"], (W, H), c["R"], c["T"].reshape(3, 1),
                                           flags=cv2.CALIB_ZERO_DISPARITY, alpha=0.0)
    return r1, r2, p1, p2


def rectified_frames(generated: Path, name: str, which: tuple[int, ...]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Rectified (left, right) BGR frames of the raw side-by-side video, at the frame indices `which`."""
    c = calibration(generated, name)
    r1, r2, p1, p2 = rectification(c)
    maps = [cv2.initUndistortRectifyMap(c[m], c[d], r, p, (W, H), cv2.CV_32FC1)
            for m, d, r, p in (("M1", "D1", r1, p1), ("M2", "D2", r2, p2))]
    cap = cv2.VideoCapture(str(generated / "test" / FOLDERS[name] / "video.mp4"))
    out, f = {}, 0
    while f <= max(which):
        ok, frame = cap.read()
        assert ok
        if f in which:
            out[f] = tuple(cv2.remap(view, mx, my, cv2.INTER_LINEAR)
                           for view, (mx, my) in zip((frame[:, :W], frame[:, W:]), maps))
        f += 1
    cap.release()
    return out


def an_occluded_point(tr: dict) -> tuple[int, int]:
    """(track, frame) occluded in the left view, in a track visible somewhere."""
    n, t = np.nonzero(tr["occluded_left"] & ~tr["occluded_left"].all(axis=1, keepdims=True))
    assert len(n), "the fixture has no occluded point"
    return int(n[0]), int(t[0])


def run_export(*args: str) -> int:
    return main(["export", *args])


@pytest.fixture(scope="module")
def exported(generated, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("export")
    paths = {"tapvid": out / "tapvid.pkl", "tapvid256": out / "tapvid256.pkl", "kubric": out / "kubric",
             "tapvid3d": out / "tapvid3d"}
    for fmt, path in paths.items():
        extra = ["--resize", "256"] if fmt == "tapvid256" else []
        assert run_export(str(generated), "--format", fmt.removesuffix("256"), "--out", str(path), *extra) == 0
    # STIR (1280x1024 H.264, the slow one) on one video: a config.yaml listing test/case_1/1 only
    config = yaml.safe_load((generated / "config.yaml").read_text())
    config["test"]["cases"] = {"case_1": {"1": config["test"]["cases"]["case_1"]["1"]}}
    config["test"]["anchors"] = {"case_1": {"1": config["test"]["anchors"]["case_1"]["1"]}}
    (out / "one").mkdir()
    (out / "one" / "config.yaml").write_text(yaml.safe_dump(config))
    paths["stir"] = out / "stir"
    assert run_export(str(out / "one"), "--format", "stir", "--out", str(paths["stir"])) == 0
    return paths


# --- TAP-Vid DAVIS pickle ---------------------------------------------------------------------------------


def test_tapvid(exported, generated):
    with open(exported["tapvid"], "rb") as f:
        data = pickle.load(f)
    with open(exported["tapvid256"], "rb") as f:
        data256 = pickle.load(f)
    assert sorted(data) == NAMES and sorted(data256) == NAMES
    for name in NAMES:
        v, tr = data[name], tracks(generated, name)
        assert v["video"].dtype == np.uint8 and v["video"].shape == (T, H, W, 3)
        assert v["points"].dtype == np.float32 and v["points"].shape == (N, T, 2)
        assert v["occluded"].dtype == bool and v["occluded"].shape == (N, T)
        # normalised raster coordinates: tapnet's points * [W, H] is raster px, pixel i's centre at i + 0.5
        np.testing.assert_allclose(v["points"] * [W, H] - 0.5, tr["points_left"], atol=1e-4)
        np.testing.assert_array_equal(v["occluded"], tr["occluded_left"])
        n, t = an_occluded_point(tr)
        assert v["occluded"][n, t]
        # resized: frames 256x256, points unchanged (normalised)
        assert data256[name]["video"].shape == (T, 256, 256, 3)
        np.testing.assert_array_equal(data256[name]["points"], v["points"])
        np.testing.assert_array_equal(data256[name]["occluded"], v["occluded"])
    # the first frame is the rectified left view, RGB
    first = rectified_frames(generated, NAMES[0], (0,))[0][0]
    np.testing.assert_array_equal(data[NAMES[0]]["video"][0], first[..., ::-1])
    np.testing.assert_array_equal(data256[NAMES[0]]["video"][0],
                                  cv2.resize(first, (256, 256), interpolation=cv2.INTER_AREA)[..., ::-1])


# --- Kubric, as CoTracker's KubricMovifDataset reads it ---------------------------------------------------


def test_kubric(exported, generated):
    root = exported["kubric"]
    assert sorted(p.name for p in root.iterdir() if p.is_dir()) == NAMES
    for name in NAMES:
        frames = sorted(os.listdir(root / name / "frames"))  # the loader's order
        assert frames == [f"{i:03d}.png" for i in range(T)]
        ann = np.load(root / name / f"{name}.npy", allow_pickle=True).item()
        assert set(ann) == {"coords", "visibility"}
        tr = tracks(generated, name)
        assert ann["coords"].dtype == np.float32 and ann["coords"].shape == (N, T, 2)
        assert ann["visibility"].dtype == bool and ann["visibility"].shape == (N, T)
        np.testing.assert_allclose(ann["coords"] - 0.5, tr["points_left"], atol=1e-4)  # raster px
        visible = np.logical_not(ann["visibility"])  # what the loader computes
        np.testing.assert_array_equal(visible, ~tr["occluded_left"])
        n, t = an_occluded_point(tr)
        assert not visible[n, t]
    rgb = cv2.imread(str(root / NAMES[0] / "frames" / "000.png"))[..., ::-1]  # imageio reads RGB
    assert rgb.shape == (H, W, 3)
    np.testing.assert_array_equal(rgb, rectified_frames(generated, NAMES[0], (0,))[0][0][..., ::-1])


# --- TAPVid-3D npz ----------------------------------------------------------------------------------------


def test_tapvid3d(exported, generated):
    root = exported["tapvid3d"]
    assert sorted(p.name for p in root.iterdir()) == [f"{n}.npz" for n in NAMES]
    for name in NAMES:
        with np.load(root / f"{name}.npz", allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        assert set(d) == {"images_jpeg_bytes", "queries_xyt", "tracks_XYZ", "visibility", "fx_fy_cx_cy"}
        tr = tracks(generated, name)
        kept = ~tr["occluded_left"].all(axis=1)  # a track never visible has no query
        k = int(kept.sum())
        assert len(d["images_jpeg_bytes"]) == T
        assert d["tracks_XYZ"].shape == (T, k, 3) and d["visibility"].shape == (T, k) and d["visibility"].dtype == bool
        assert d["queries_xyt"].shape == (k, 3) and d["fx_fy_cx_cy"].shape == (4,)
        _, _, p1, _ = rectification(calibration(generated, name))
        fx, fy, cx, cy = d["fx_fy_cx_cy"]
        np.testing.assert_allclose([fx, fy, cx - 0.5, cy - 0.5], [p1[0, 0], p1[1, 1], p1[0, 2], p1[1, 2]], rtol=1e-9)
        xyz = d["tracks_XYZ"].transpose(1, 0, 2)  # [k, T, 3] metres
        np.testing.assert_allclose(xyz[..., 2] * 1000, tr["depth_mm"][kept], rtol=1e-5)
        u = xyz[..., 0] / xyz[..., 2] * fx + cx - 0.5  # the colab's projection, raster -> OpenCV px
        v = xyz[..., 1] / xyz[..., 2] * fy + cy - 0.5
        np.testing.assert_allclose(np.stack([u, v], -1), tr["points_left"][kept], atol=1e-3)
        np.testing.assert_array_equal(d["visibility"].T, ~tr["occluded_left"][kept])
        n, t = an_occluded_point(tr)
        assert not d["visibility"][t, int(kept[:n].sum())]
        q_t = d["queries_xyt"][:, 2].astype(int)
        assert np.all(~tr["occluded_left"][kept][np.arange(k), q_t])  # a query frame is visible
        assert np.all(tr["occluded_left"][kept][np.arange(k)[:, None], np.arange(T)[None]][
                          np.arange(T)[None] < q_t[:, None]])  # ... the first one
        np.testing.assert_allclose(d["queries_xyt"][:, :2] - 0.5, tr["points_left"][kept][np.arange(k), q_t],
                                   atol=1e-4)
    jpeg = cv2.imdecode(np.frombuffer(d["images_jpeg_bytes"][0], np.uint8), cv2.IMREAD_COLOR)
    ref = rectified_frames(generated, NAMES[-1], (0,))[0][0]
    assert jpeg.shape == (H, W, 3) and np.abs(jpeg.astype(int) - ref).mean() < 3


# --- STIR clip tree, as STIRLoader reads it ---------------------------------------------------------------


def stir_centres(seg_png: Path) -> np.ndarray:
    """STIRLoader's getcentersfromseg: outer bounding boxes' (x + w // 2, y + h // 2)."""
    gray = cv2.cvtColor(cv2.imread(str(seg_png)), cv2.COLOR_BGR2GRAY)
    contours, _ = cv2.findContours(gray, cv2.RETR_TREE, cv2.CHAIN_APPROX_SIMPLE)
    return np.array(sorted((x + w // 2, y + h // 2) for x, y, w, h in map(cv2.boundingRect, contours)))


def test_stir(exported, generated):
    root, name = exported["stir"], NAMES[0]
    clip = root / name / "left" / "seq00"
    right = root / name / "right" / "seq00"
    assert [p.name for p in root.glob("*/left*/seq*")] == ["seq00"]
    # calib.json: the rectified pair, scaled 8x to 1280x1024 (OpenCV px: (x + 0.5) * 8 - 0.5), T in metres
    cal = json.loads((root / name / "calib.json").read_text())
    c = calibration(generated, name)
    _, _, p1, p2 = rectification(c)
    s = 8.0
    for key, p in (("leftcameramat", p1), ("rightcameramat", p2)):
        np.testing.assert_allclose(cal[key], [[p[0, 0] * s, 0, (p[0, 2] + 0.5) * s - 0.5],
                                              [0, p[1, 1] * s, (p[1, 2] + 0.5) * s - 0.5], [0, 0, 1]], rtol=1e-9)
    assert np.all(np.array(cal["leftdistortioncoeffs"]) == 0) and np.all(np.array(cal["rightdistortioncoeffs"]) == 0)
    np.testing.assert_array_equal(cal["rotation"], np.eye(3))
    t_m = np.array(cal["translation"])
    assert t_m[0] < 0 and t_m[1] == t_m[2] == 0  # OpenCV's left -> right T
    np.testing.assert_allclose(np.linalg.norm(t_m), np.linalg.norm(c["T"]) / 1000, rtol=1e-9)
    # one video per view, named as STIRLoader's filterlength parses it; 1280x1024, T frames
    for seq in (clip, right):
        (mp4,) = (seq / "frames").glob("*.mp4")
        start, end, *_ = mp4.name.split("ms-")
        assert int(start) == 0 and int(end) == round(1000 * T / 25)
        cap = cv2.VideoCapture(str(mp4))
        frames = []
        while (got := cap.read())[0]:
            frames.append(got[1])
        assert len(frames) == T and frames[0].shape == (1024, 1280, 3)
        assert len(list(seq.glob("*_icgstart.png"))) == len(list(seq.glob("*_icgend.png"))) == 1
        ref = rectified_frames(generated, name, (0,))[0][0 if seq == clip else 1]
        assert np.abs(frames[0].astype(int) - cv2.resize(ref, (1280, 1024))).mean() < 3
    # the points: exact positions in the JSON, one disc each in the segmentations (contour centre = rounded)
    tr = tracks(generated, name)
    key = str(root.resolve() / name / "left" / "seq00")
    gt = {w: json.loads((root / f"gt_positions_{w}_all_synthsurg.json").read_text())[key] for w in ("start", "end")}
    gt3 = json.loads((root / "gt_3d_positions_start_all_synthsurg.json").read_text())[key]
    canvas = lambda uv: (uv + 0.5) * s - 0.5  # noqa: E731
    start_all = canvas(tr["points_left"][:, 0])
    idx = [int(np.argmin(np.abs(start_all - p).sum(axis=1))) for p in gt["start"]]
    assert len(idx) > N // 2 and len(set(idx)) == len(idx)
    both = ~(tr["occluded_left"][:, [0, -1]].any(1) | tr["occluded_right"][:, [0, -1]].any(1))
    assert both[idx].all()  # only points seen in both views at both ends
    np.testing.assert_allclose(gt["start"], start_all[idx], atol=1e-4)
    np.testing.assert_allclose(gt["end"], canvas(tr["points_left"][idx, -1]), atol=1e-4)
    for seq, side in ((clip, "left"), (right, "right")):
        for w, f in (("start", 0), ("end", -1)):
            want = np.round(canvas(tr[f"points_{side}"][idx, f])).astype(int)
            np.testing.assert_array_equal(stir_centres(seq / "segmentation" / f"icg{w}seg.png"),
                                          np.array(sorted(map(tuple, want))))
    # 3D (mm, rectified left camera): back-projection of the exact point with this test's P1
    z = tr["depth_mm"][idx, 0].astype(np.float64)
    uv = tr["points_left"][idx, 0].astype(np.float64)
    np.testing.assert_allclose(gt3, np.column_stack([(uv[:, 0] - p1[0, 2]) * z / p1[0, 0],
                                                     (uv[:, 1] - p1[1, 2]) * z / p1[1, 1], z]), rtol=1e-5, atol=1e-4)


# --- refusals ---------------------------------------------------------------------------------------------


def test_a_video_without_tracks_is_refused(tiny_dataset, tmp_path, capsys):
    assert run_export(str(tiny_dataset), "--format", "tapvid", "--out", str(tmp_path / "x.pkl")) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "tracks.npz" in err and "generate --tracks N" in err
    assert "case_1" in err and not (tmp_path / "x.pkl").exists()


def test_bad_arguments_are_refused(exported, generated, tmp_path, capsys):
    assert run_export(str(generated), "--format", "stir", "--out", str(tmp_path / "s"), "--resize", "256") == 2
    assert "--resize" in capsys.readouterr().err and not (tmp_path / "s").exists()
    assert run_export(str(generated), "--format", "kubric", "--out", str(exported["kubric"])) == 2
    assert "already exists" in capsys.readouterr().err


# --- what CoTracker's Kubric loader would do, and which videos are exported -------------------------------


def test_kubric_warns_with_the_numbers_when_cotracker_would_fail(tmp_path, capsys):
    from tests.points.toy_tracks import write_toy_points

    # 30 frames of 4 tracks, 2 of them occluded on frames 12-17: clip starts 0-5, counting frames s and s + 12
    toy = write_toy_points(tmp_path / "ds", n=30, occluded={0: range(12, 18), 1: range(12, 18)})
    assert run_export(str(toy), "--format", "kubric", "--out", str(tmp_path / "k")) == 0
    assert capsys.readouterr().err == (
        "warning: case_1_1: 6 of 6 clip starts give fewer than CoTracker's traj_per_sample 768 tracks visible on the "
        "clip's frames 0 and 12 (as few as 6): its Kubric loader replaces those samples with zeros (generate more "
        "--tracks, or train with a smaller traj_per_sample)\n")
    assert (tmp_path / "k" / "case_1_1" / "case_1_1.npy").is_file()  # written all the same
    short = write_toy_points(tmp_path / "short", n=20)
    assert run_export(str(short), "--format", "kubric", "--out", str(tmp_path / "k2")) == 0
    assert capsys.readouterr().err == (
        "warning: case_1_1: 20 frames, fewer than CoTracker's sequence_len 24: its Kubric loader fails on every "
        "sample (generate more --frames, or train with a shorter sequence_len)\n")


def test_cotracker_shortfall_counts_by_hand():
    from synthsurg.points.exports import ExportVideo
    from synthsurg.points.exports.kubric import cotracker_shortfall

    occ = np.zeros((10, 28), bool)  # 10 tracks, 28 frames: starts 0-3, each clip counts frames s and s + 12
    occ[:6, 15] = True  # start 3 sees 10 + 4 = 14 tracks, the others 20
    video = ExportVideo("v", 8, 8, 25.0, np.eye(3, 4), np.eye(3, 4), {"points_left": np.zeros((10, 28, 2)),
                                                                      "occluded_left": occ}, iter)
    assert cotracker_shortfall(video, traj_per_sample=20).startswith("v: 1 of 4 clip starts give fewer than "
                                                                     "CoTracker's traj_per_sample 20")
    assert "(as few as 14)" in cotracker_shortfall(video, traj_per_sample=20)
    assert cotracker_shortfall(video, traj_per_sample=14) is None
    assert cotracker_shortfall(video, seq_len=28, traj_per_sample=20) is None  # one start, frames 0 and 14
    assert cotracker_shortfall(video, seq_len=29).startswith("v: 28 frames, fewer than CoTracker's sequence_len 29")


def test_export_takes_the_evaluated_subsets_as_points_does(tmp_path, capsys):
    from tests.points.toy_tracks import write_toy_points

    toy = write_toy_points(tmp_path / "ds", n=24)
    assert run_export(str(toy), "--format", "tapvid3d", "--out", str(tmp_path / "a")) == 0
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["case_1_1.npz"]  # points' case_1/1
    config = yaml.safe_load((toy / "config.yaml").read_text())
    config["test"]["is_to_evaluate"] = False
    (toy / "config.yaml").write_text(yaml.safe_dump(config))
    assert run_export(str(toy), "--format", "tapvid3d", "--out", str(tmp_path / "b")) == 2
    assert "no videos to export" in capsys.readouterr().err and not (tmp_path / "b").exists()
    assert run_export(str(toy), "--format", "tapvid3d", "--out", str(tmp_path / "b"), "--subset", "test") == 0
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["case_1_1.npz"]
