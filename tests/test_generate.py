"""Generated datasets end to end: read back by the toolkit, scored perfectly by the oracle,
deterministic, resumable, and never overwritten by accident."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synthsurg.cli import main
from synthsurg.errors import InputError
from synthsurg.files import sha256_of
from synthsurg.pipeline import generate
from synthsurg.format.surgt import read_config
from synthsurg.surgt.protocol import load_video
from synthsurg.format.rectify import stereo_rectify
from tests.conftest import ALL_OPTICS, tiny_spec


def video_folders(root: Path):
    return sorted(p for p in (root / "test").glob("case_*/*") if p.is_dir())


def test_layout_and_readers(generated):
    cfg = read_config(generated / "config.yaml")
    test = [s for s in cfg.subsets if s.name == "test"][0]
    assert [(v.case, v.video) for v in test.videos] == [("case_1", "1"), ("case_1", "2"), ("case_2", "1")]
    for entry in test.videos:
        data = load_video(entry.path)
        assert data.info.width_px == 160 and data.info.height_px == 128 and len(data.gt) == 2
        assert all(len(g) == 24 for g in data.gt) and len(entry.anchors) == 2
        assert all(a and a[0] < 24 for a in entry.anchors)
        assert np.any(data.calib.d1) and not np.allclose(data.calib.r, np.eye(3))  # rectification is not identity
    manifest = json.loads((generated / "manifest.json").read_text())
    assert manifest["files"]["test/case_1/1/gt_rectified_0.yaml"] == sha256_of(generated / "test/case_1/1/gt_rectified_0.yaml")
    assert manifest["packages"]["mitsuba"] and (generated / "spec.yaml").is_file()
    assert not list(generated.rglob("*.partial"))


def test_oracle_scores_exactly_one(generated, tmp_path):
    out = tmp_path / "s.json"
    assert main(["evaluate", str(generated), "--tracker", "oracle", "--json", str(out), "--quiet"]) == 0
    d = json.loads(out.read_text())["test"]
    assert (d["rob_2d"], d["acc_2d"], d["rob_3d"], d["eao"]) == (1.0, 1.0, 1.0, 1.0)
    assert d["err_2d"] == 0.0 and d["err_3d"] == 0.0


def test_q_reconstructs_the_simulated_point(generated):
    for folder in video_folders(generated):
        data = load_video(folder)
        q = stereo_rectify(data.calib, data.info.width_px, data.info.height_px).q
        rows = np.genfromtxt(folder / "gt_exact_0.csv", delimiter=",", skip_header=2,
                             usecols=(0, 1, 4, 5, 6, 7, 8, 9, 10))
        assert len(rows) == 24
        u_l, v_l, u_r, v_r = rows[:, 2], rows[:, 3], rows[:, 4], rows[:, 5]
        assert np.abs(v_l - v_r).max() < 1e-9  # rectified: same row
        hom = q @ np.stack([u_l, v_l, u_l - u_r, np.ones(len(u_l))])
        assert np.abs((hom[:3] / hom[3]).T - rows[:, 6:9]).max() < 1e-6  # mm
        # the integer boxes are centred on the rounded exact pixel
        for f, g in enumerate(data.gt[0]):
            if g.box_left is not None:
                assert g.box_left[0] + g.box_left[2] // 2 == round(u_l[f])
                assert g.box_right[1] + g.box_right[3] // 2 == round(v_r[f])


def test_same_seed_same_bytes(generated, tmp_path):
    again = tmp_path / "again"
    generate(tiny_spec(optics=ALL_OPTICS), again, n=3, seed=7, n_keypoints=2, per_case=2, variant="llvm_ad_rgb",
             progress=False, n_tracks=64, with_dense=True)
    for a, b in zip(video_folders(generated), video_folders(again)):
        for name in ("gt_rectified_0.yaml", "gt_rectified_1.yaml", "gt_exact_0.csv", "calibration.yaml", "info.yaml",
                     "events_0.json", "events_1.json", "tracks.npz", "dense.npz", "video.mp4"):
            assert (a / name).read_bytes() == (b / name).read_bytes(), name
    other = tmp_path / "other"
    generate(tiny_spec(), other, n=1, seed=8, n_keypoints=2, per_case=2, variant="llvm_ad_rgb", progress=False)
    assert (other / "test/case_1/1/calibration.yaml").read_bytes() != (generated / "test/case_1/1/calibration.yaml").read_bytes()


def test_resume_redoes_only_unfinished_and_refuses_other_args(tmp_path):
    spec = tiny_spec(video={"n_frames": 6})
    out = tmp_path / "ds"
    generate(spec, out, n=2, seed=1, variant="llvm_ad_rgb", progress=False)
    kept = out / "test/case_1/1/video.mp4"
    before = kept.stat().st_mtime_ns
    second = out / "test/case_1/2"
    digest = sha256_of(second / "gt_rectified_0.yaml")
    # a crash mid-video leaves only a .partial folder: simulate it
    second.rename(second.with_name(".2.partial"))
    generate(spec, out, n=2, seed=1, variant="llvm_ad_rgb", progress=False)
    assert kept.stat().st_mtime_ns == before and sha256_of(second / "gt_rectified_0.yaml") == digest
    assert not (out / "test/case_1/.2.partial").exists()
    with pytest.raises(InputError, match="--overwrite"):
        generate(spec, out, n=2, seed=2, variant="llvm_ad_rgb", progress=False)
    generate(spec, out, n=1, seed=2, variant="llvm_ad_rgb", overwrite=True, progress=False)
    assert not (out / "test/case_1/2").exists()


def test_cli_bad_arguments_one_line(tmp_path):
    for args, needle in ((["--resolution", "161x128"], "must be even"), (["--resolution", "big"], "WxH"),
                         (["--preset", "nope"], "preset not found"), (["--n", "0"], "--n must be at least 1")):
        r = subprocess.run([sys.executable, "generate.py", "--out", str(tmp_path / "x"), "--quiet", *args],
                           capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
        assert r.returncode == 2 and needle in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr


def test_preview_pictures(generated, tmp_path):
    import cv2 as cv

    assert main(["preview", str(generated), "--out", str(tmp_path)]) == 0
    folder = tmp_path / "test" / "case_1" / "1"
    sheet = cv.imread(str(folder / "preview_sheet.png"))
    green = (sheet[..., 1] > 150) & (sheet[..., 0] < 60) & (sheet[..., 2] < 60)  # the visible boxes
    assert green.sum() > 20
    assert (folder / "preview.gif").stat().st_size > 1000
    scene = cv.imread(str(folder / "preview_scene3d.png"))
    assert scene is not None and scene.std() > 10  # a picture, not a blank


def test_motion_blur_changes_pixels_not_truth(tmp_path):
    base = dict(video={"n_frames": 6}, camera={"path": "handheld", "tremor_deg": 3.0})
    sharp, blurred = tmp_path / "sharp", tmp_path / "blur"
    generate(tiny_spec(**base), sharp, n=1, seed=4, variant="llvm_ad_rgb", progress=False)
    generate(tiny_spec(**base, optics={"motion_blur_px": 0.01, "motion_blur_subframes": 3}), blurred, n=1, seed=4,
             variant="llvm_ad_rgb", progress=False)
    a, b = sharp / "test/case_1/1", blurred / "test/case_1/1"
    assert (a / "gt_rectified_0.yaml").read_bytes() == (b / "gt_rectified_0.yaml").read_bytes()
    assert (a / "gt_exact_0.csv").read_bytes() == (b / "gt_exact_0.csv").read_bytes()
    assert (a / "video.mp4").read_bytes() != (b / "video.mp4").read_bytes()


def test_event_labels_match_the_exact_truth(generated):
    seen = 0
    for folder in video_folders(generated):
        cfg_anchors = [v.anchors for s in read_config(generated / "config.yaml").subsets for v in s.videos
                       if v.path == folder][0]
        for k in (0, 1):
            ev = json.loads((folder / f"events_{k}.json").read_text())
            assert ev["video_id"] == f"{folder.parent.name}_{folder.name}" and ev["dataset"] == "synthsurg"
            assert tuple(ev["anchors"]) == cfg_anchors[k]
            reasons = [line.split(",")[3] for line in (folder / f"gt_exact_{k}.csv").read_text().splitlines()[2:]]
            hidden = {f for f, r in enumerate(reasons) if {"occluded_tool", "hidden_tool"} & set(r.split("+"))}
            spans = {f for e in ev["events"] if e["type"] == "i_o" for f in range(e["start_frame"], e["end_frame"] + 1)}
            assert spans == hidden
            seen += len(spans)
    assert seen > 0  # the tool pass does hide keypoints in this dataset


def test_verify_passes_and_catches_corruption(generated, tmp_path):
    import shutil

    from synthsurg.verify import verify

    assert verify(generated) == []
    bad = tmp_path / "bad"
    shutil.copytree(generated, bad)
    gt_file = bad / "test/case_1/2/gt_rectified_0.yaml"
    lines = gt_file.read_text().splitlines()
    f = next(i for i, line in enumerate(lines) if "null" not in line)
    prefix, rest = lines[f].split("[[", 1)
    u = int(rest.split(",")[0])
    lines[f] = f"{prefix}[[{u + 3}," + rest.split(",", 1)[1]  # move the left box 3 px
    gt_file.write_text("\n".join(lines) + "\n")
    problems = verify(bad)
    assert any("gt_rectified_0.yaml: sha256 differs" in p for p in problems)
    assert any(p.startswith(f"case_1/2: keypoint 0, frame {f}: box not centred") for p in problems)
    # a different calibration: the written Q no longer reconstructs the exact points
    manifest = json.loads((bad / "manifest.json").read_text())
    calib = bad / "test/case_2/1/calibration.yaml"
    calib.write_text(calib.read_text().replace("-5.", "-6.", 1) if "-5." in calib.read_text()
                     else calib.read_text().replace("e+00", "1e+00", 1))
    manifest["files"] = {k: sha256_of(bad / k) for k in manifest["files"]}  # hide it from the checksums
    (bad / "manifest.json").write_text(json.dumps(manifest))
    problems = verify(bad)
    assert any(p.startswith("case_2/1: keypoint 0, frame 0:") for p in problems), problems
    assert main(["verify", str(bad)]) == 1 and main(["verify", str(generated)]) == 0


def test_point_tracks_are_rectified_and_triangulate(generated):
    from synthsurg.format.tracks import read_tracks

    for folder in video_folders(generated):
        t = read_tracks(folder)
        assert t["points_left"].shape == (64, 24, 2) and t["occluded_right"].shape == (64, 24)
        data = load_video(folder)
        rect = stereo_rectify(data.calib, 160, 128)
        vis = ~t["occluded_left"] & ~t["occluded_right"]
        assert vis.mean() > 0.3
        pl, pr = t["points_left"][vis], t["points_right"][vis]
        assert np.abs(pl[:, 1] - pr[:, 1]).max() < 1e-3  # same row
        baseline = -rect.p2[0, 3] / rect.p2[0, 0]
        z = rect.p1[0, 0] * baseline / (pl[:, 0] - pr[:, 0])  # depth from disparity
        assert np.allclose(z, t["depth_mm"][vis], rtol=1e-4)
        outside = (t["points_left"][..., 0] < 0) | (t["points_left"][..., 0] > 159)
        assert np.all(t["occluded_left"][outside])


def test_dense_maps_round_trip_and_agree_with_the_keypoints(generated):
    from synthsurg.format.dense import DenseReader

    for folder in video_folders(generated):
        rows = np.loadtxt(folder / "gt_exact_0.csv", delimiter=",", skiprows=2, usecols=(0, 1, 4, 5, 6, 7, 8, 9, 10))
        with DenseReader(folder) as dense:
            assert len(dense) == 24 and (dense.width_px, dense.height_px) == (160, 128)
            first, last = dense[0], dense[23]
            assert np.isnan(first.flow_backward).all() and np.isnan(last.flow_forward).all()
            checked = 0
            for f in range(23):
                d = dense[f]
                assert d.depth_left.shape == (128, 160) and d.flow_forward.shape == (128, 160, 2)
                assert d.depth_left.dtype == np.float32 and d.shape_left.dtype == np.int8
                # the keypoint's own pixel (nearest) shows tissue at about its depth, where it is visible; by a
                # tool's edge (within a pixel) the pixel centre may fall on the tool while the point does not, so
                # there only one of the four pixels around the point has to show tissue
                _, vis, ul, vl, ur, _, _, _, z = rows[f]
                i, j = int(round(vl)), int(round(ul))
                if vis and np.all(d.shape_left[i - 1:i + 2, j - 1:j + 2] == 0):
                    checked += 1
                    assert abs(d.depth_left[i, j] / z - 1) < 0.02
                    assert abs(d.disparity_left[i, j] - (ul - ur)) < 0.05 * (ul - ur)
                elif vis:
                    i0, j0 = int(np.floor(vl)), int(np.floor(ul))
                    assert np.any(d.shape_left[i0:i0 + 2, j0:j0 + 2] == 0)
            assert checked >= 0.5 * rows[:23, 1].sum()  # most visible frames are clear of tool edges
            with pytest.raises(IndexError, match="frame 24"):
                dense[24]


def test_verify_catches_dense_maps_that_disagree(generated, tmp_path):
    import shutil

    from synthsurg.files import write_npz
    from synthsurg.verify import verify

    bad = tmp_path / "bad"
    shutil.copytree(generated, bad)
    path = bad / "test/case_1/1/dense.npz"
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["flow_forward_000010"] = arrays["flow_forward_000010"] + np.float32(1.5)  # 1.5 px off in x and y
    arrays["depth_left_000004"] = arrays["depth_left_000004"] * np.float32(1.1)
    write_npz(path, arrays)
    manifest = json.loads((bad / "manifest.json").read_text())
    manifest["files"] = {k: sha256_of(bad / k) for k in manifest["files"]}  # hide it from the checksums
    (bad / "manifest.json").write_text(json.dumps(manifest))
    problems = verify(bad)
    assert any(p.startswith("case_1/1: frame 10: forward flow differs from the tracks") for p in problems), problems
    assert "case_1/1: frame 4: depth differs from the tracks' depth" in problems


def test_verify_catches_flow_that_does_not_fit_the_images(tmp_path):
    """Without tracks (and without interlacing, which mixes frames), the rendered images alone catch a flow
    moved by 1.5 px."""
    from synthsurg.files import write_npz
    from synthsurg.verify import verify

    out = tmp_path / "ds"
    generate(tiny_spec(optics={"noise_levels": 2.0, "auto_exposure": True}), out, n=1, seed=3,
             variant="llvm_ad_rgb", progress=False, with_dense=True)
    assert verify(out) == []
    path = out / "test/case_1/1/dense.npz"
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["flow_backward_000012"] = arrays["flow_backward_000012"] + np.float32(1.5)
    write_npz(path, arrays)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["files"] = {k: sha256_of(out / k) for k in manifest["files"]}
    (out / "manifest.json").write_text(json.dumps(manifest))
    problems = verify(out)
    assert len(problems) == 1 and problems[0].startswith("case_1/1: frame 12: backward flow does not fit the images"), problems


def test_smoke_and_blood_make_visible_keypoints_difficult():
    import dataclasses

    from synthsurg.truth.video_truth import image_difficulty
    from synthsurg.truth.keypoints import MaterialPoint, positions
    from synthsurg.format.gt_exact import KeypointFrame
    from synthsurg.world.blood import Bleed, BloodMap
    from synthsurg.world.timeline import build_world

    seen = KeypointFrame((10.0, 10.0), (5.0, 10.0), (0.0, 0.0, 50.0), True, False, "", (5, 5, 10, 10), (0, 5, 10, 10))
    hidden = KeypointFrame((10.0, 10.0), (5.0, 10.0), (0.0, 0.0, 50.0), False, False, "occluded_tool", None, None)
    points = [MaterialPoint(100, (0.2, 0.3, 0.5)), MaterialPoint(2000, (0.2, 0.3, 0.5))]
    thick = build_world(tiny_spec(optics={"smoke": 1.0}, truth={"difficult_smoke": 0.0}), 0, 0)
    out = image_difficulty([seen, hidden], points, thick, 0.0, 1)
    assert out[0].difficult and out[0].reasons == "smoke" and out[1] == hidden  # any haze counts; hidden stays hidden
    clear = build_world(tiny_spec(), 0, 0)
    assert clear.blood is None and image_difficulty([seen], points[:1], clear, 0.0, 1) == [seen]  # neither in the spec
    # a 3 mm pool from t = 1 s over the first keypoint, 20 mm from the second
    x, y, _ = positions(points[:1], clear.tissue.faces, clear.tissue.vertices_mm)[0]
    pool = Bleed(float(x), float(y), 1.0, 1e6, 3.0, 1.0, (1.0, 0.0), 1e9)
    bloody = dataclasses.replace(clear, blood=BloodMap((pool,), 200.0, 100, np.zeros((100, 100))))
    assert np.linalg.norm(np.subtract(*positions(points, clear.tissue.faces, clear.tissue.vertices_mm))) > 20
    assert image_difficulty([seen, seen], points, bloody, 0.9, 1) == [seen, seen]  # before it bleeds
    out = image_difficulty([seen, seen, hidden], [*points, points[0]], bloody, 2.0, 1)
    assert out[0].difficult and out[0].reasons == "blood" and out[1] == seen and out[2] == hidden


def test_bleeding_end_to_end(tmp_path):
    """Pools welling up over the middle of the view, 40 mm wide within a second (wider than the region
    keypoints are chosen from): the keypoint under blood turns difficult (reason
    blood, event o), and verify (dense checks included) finds nothing wrong."""
    from synthsurg.verify import verify

    out = tmp_path / "ds"
    spec = tiny_spec(tools={"passes_per_min": 0}, blood={"bleeds_per_min": 300, "offset_mm": [0, 2], "rate_mm2_s": 1e5,
                                                          "max_radius_mm": 40, "hold_s": 100},
                     truth={"min_scored_fraction": 0})  # an anchor is enough: the pool covers the keypoint early
    generate(spec, out, n=1, seed=2, variant="llvm_ad_rgb", progress=False, with_dense=True)
    folder = out / "test/case_1/1"
    rows = [line.split(",") for line in (folder / "gt_exact_0.csv").read_text().splitlines()[2:]]
    bloody = {int(r[0]) for r in rows if "blood" in r[3].split("+")}
    assert rows[0][1:3] == ["1", "0"] and 0 < len(bloody) < len(rows)  # clear at the start, then under a pool
    assert all(rows[f][1:3] == ["1", "1"] for f in bloody)
    ev = json.loads((folder / "events_0.json").read_text())
    assert {f for e in ev["events"] if e["type"] == "o" for f in range(e["start_frame"], e["end_frame"] + 1)} >= bloody
    assert verify(out) == []


def test_tracks_on_the_instruments_verify_against_the_dense_maps(tmp_path):
    """Many passes: some track points lie on the tools (shape i + 1), in proportion to the view they cover;
    those seen lie on their tool's pixels, with its depth and flow (verify), and a wrong surface is caught."""
    from synthsurg.files import write_npz
    from synthsurg.format.tracks import read_tracks
    from synthsurg.verify import verify

    out = tmp_path / "ds"
    generate(tiny_spec(video={"n_frames": 12}, tools={"passes_per_min": 60, "dwell_s": [0.3, 0.5]}), out, n=1, seed=4,
             variant="llvm_ad_rgb", progress=False, n_tracks=512, with_dense=True)
    folder = out / "test/case_1/1"
    t = read_tracks(folder)
    tool = t["shape"] > 0
    seen_on_tool = ~t["occluded_left"][tool]
    assert 0 < tool.sum() < 512 and seen_on_tool.any(), (tool.sum(), seen_on_tool.sum())
    assert verify(out) == []
    i = int(np.flatnonzero(tool)[np.argmax(seen_on_tool.sum(axis=1))])  # the tool point seen most often
    t["shape"][i] = 0  # claim it lies on the tissue
    write_npz(folder / "tracks.npz", t)
    assert any("lie on another surface" in p for p in verify(out))


def test_a_scene_without_tools_never_shows_instrument_occlusion(tmp_path):
    """The rigid cadaver (no instruments) with tall, narrow lobes and a camera moving fast between views:
    lobes hide keypoints' patches, so events name o_o, never i_o, and the reasons never name a tool."""
    from synthsurg.spec import load_preset
    from synthsurg.verify import verify

    out = tmp_path / "ds"
    spec = load_preset("rigid-cadaver", {
        "video.width_px": 160, "video.height_px": 128, "video.n_frames": 40, "video.spp": 1, "tissue.grid": 128,
        "tissue.texture_px": 256, "tissue.lobes": 40, "tissue.lobe_height_mm": [8, 12], "tissue.lobe_radius_mm": [3, 5],
        "camera.move_mm": [30, 40], "camera.move_s": [0.8, 1.2], "camera.hold_s": [0, 0.2],
        "tissue.texture": "abdomen", "organs.solid": 0, "organs.bowel": 0, "organs.fat": 0, "organs.fascia": 0})
    # (lobes alone hide here, over the bed this test was made with)
    generate(spec, out, n=2, seed=1, n_keypoints=4, per_case=2, variant="llvm_ad_rgb", progress=False)
    reasons, types = set(), set()
    for folder in video_folders(out):
        for k in range(4):
            types |= {e["type"] for e in json.loads((folder / f"events_{k}.json").read_text())["events"]}
            reasons |= {r for line in (folder / f"gt_exact_{k}.csv").read_text().splitlines()[2:]
                        for r in line.split(",")[3].split("+") if r}
    assert "o_o" in types and {"hidden_tissue", "occluded_tissue"} & reasons  # tissue does hide patches here
    assert "i_o" not in types and not {"occluded_tool", "hidden_tool"} & reasons, (types, reasons)
    assert verify(out) == []  # the o_o spans are exactly the frames whose reasons name tissue


def test_organ_scene_truth_is_exact_and_reproducible(tmp_path):
    """Organs lying on the bed, each its own Mitsuba shape: track points fall on several of them, the dense
    maps and tracks verify (depth, flow, surfaces; across the organs' depth edges), keypoints have anchors,
    and the same seed gives the same truth bytes."""
    from synthsurg.format.tracks import read_tracks
    from synthsurg.verify import verify
    from synthsurg.world.timeline import build_world

    spec = tiny_spec(video={"n_frames": 12}, organs={"solid": 1, "bowel": 2, "fat": 1, "fascia": 1, "spread_mm": 12.0})
    folders = []
    for name in ("a", "b"):
        generate(spec, tmp_path / name, n=1, seed=3, n_keypoints=2, variant="llvm_ad_rgb", progress=False,
                 n_tracks=256, with_dense=True)
        folders.append(tmp_path / name / "test/case_1/1")
    for name in ("gt_rectified_0.yaml", "gt_rectified_1.yaml", "gt_exact_0.csv", "events_0.json", "tracks.npz",
                 "dense.npz"):
        assert (folders[0] / name).read_bytes() == (folders[1] / name).read_bytes(), name
    assert verify(tmp_path / "a") == []
    t = read_tracks(folders[0])
    tissue = build_world(spec, 3, 0).tissue  # the world the video was rendered from
    on_tissue = t["face"][t["shape"] == 0]
    kinds = {tissue.parts[k].kind for k in tissue.face_part()[on_tissue]}
    assert len(kinds) >= 3, kinds  # the bed and at least two kinds of organ
