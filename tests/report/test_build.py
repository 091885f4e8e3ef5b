"""`python -m synthsurg report`: the page, its overlays, bad input, and the page in a real browser."""

import dataclasses
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from synthsurg.cli import main
from synthsurg.report.build import build_report
from synthsurg.report.overlay import FAIL_BGR, lost_frames, overlay_clip, worst_video
from synthsurg.surgt.toy import moving_gt, write_dataset

N = 40


@pytest.fixture(scope="module")
def scored(tmp_path_factory):
    """A toy dataset (3 videos, events on one) and the result files of two trackers: the oracle, and one that
    gives the GT boxes until frame 15, then boxes 100 px off (IoU 0): its 10th miss in a row, frame 24, is
    its 2D failure."""
    tmp = tmp_path_factory.mktemp("report")
    root = write_dataset(tmp / "ds", {
        ("case_1", "1"): ([moving_gt(N)], [[0, 10]]),
        ("case_1", "2"): ([moving_gt(N, difficult=range(3, 6))], [[0]]),
        ("case_2", "1"): ([moving_gt(N)], [[5]]),
    }, width_px=96, height_px=64)
    ev = {"events": [{"type": "s", "start_frame": 3, "end_frame": 5}, {"type": "d", "start_frame": 20, "end_frame": 29}]}
    (root / "test/case_1/2/events_0.json").write_text(json.dumps(ev))
    results = []
    for tracker in ("oracle", "oracle-drift=15"):
        out = tmp / f"{tracker}.json"
        assert main(["evaluate", str(root), "--tracker", tracker, "--events", "--json", str(out), "--quiet",
                     "--jobs", "1"]) == 0
        results.append(out)
    return root, results


def test_the_json_records_each_anchor_and_its_failure(scored):
    _, (oracle, drift) = scored
    d = json.loads(drift.read_text())
    assert d["schema_version"] == 2 and d["tracker"] == "oracle-drift=15"
    (a,) = d["test"]["cases"]["case_2"]["videos"]["1"]["keypoints"][0]["anchors"]
    assert (a["anchor"], a["init_frame"], a["first_frame"]) == (5, 5, 6)
    assert a["iou"][:9] == [1.0] * 9 and a["iou"][9:19] == [0.0] * 10  # frames 6-14, then the misses 15-24
    assert a["fail_2d_frame"] == 24 and a["fail_3d_frame"] is None  # 100 px off is 50 mm: within the 100 mm threshold
    assert a["iou"][19:] == [None] * (N - 25)  # not scored in 2D after the failure
    # the toy GT box: 12 px at u = 20 + f (left view), v = 14; the tracker's boxes until the video ends
    assert len(a["box_left"]) == N - 6 and a["box_left"][0] == [26, 14, 12, 12] and a["box_left"][9][0] == 135
    ok = json.loads(oracle.read_text())["test"]["cases"]["case_2"]["videos"]["1"]["keypoints"][0]["anchors"][0]
    assert ok["fail_2d_frame"] is None and ok["iou"] == [1.0] * (N - 6)
    assert json.loads(oracle.read_text())["test"]["eao_curve"] == [1.0] * (N - 1)


def test_the_page_has_every_figure_and_the_overlays(scored, tmp_path):
    root, results = scored
    page, marks = build_report(results, tmp_path / "rep", root)
    text = page.read_text()
    imgs = re.findall(r'<img src="([^"]+)"', text)
    for name in ("test_eao_curve.png", "test_ar_2d.png", "test_ar_3d.png", "test_cases.png", "test_events.png",
                 "overlay_0.gif", "overlay_1.gif"):
        assert f"img/{name}" in imgs
    assert all((tmp_path / "rep" / src).stat().st_size > 0 for src in imgs)
    assert "<th>EAO</th>" in text and "oracle-drift=15" in text
    assert marks["oracle"] == [] and {"frame": 24, "kind": "2D failure"} in marks["oracle-drift=15"]
    # the self-check listens for errors before the first image can fail (an early error is not missed)
    assert text.index('addEventListener("error"') < text.index("</head>") < text.index("<img ")


def test_a_failure_frame_is_marked_in_the_overlay(scored, tmp_path):
    root, (_, drift) = scored
    subsets = {k: v for k, v in json.loads(drift.read_text()).items() if k == "test"}
    worst = worst_video(subsets)
    assert worst.anchor["fail_2d_frame"] is not None
    out = tmp_path / "clip.gif"
    marks = overlay_clip(root, worst, out, "drift")
    fail = worst.anchor["fail_2d_frame"]
    assert {"frame": fail, "kind": "2D failure"} in marks
    gif = Image.open(out)
    durations, borders = [], []
    for i in range(gif.n_frames):
        gif.seek(i)
        rgb = np.asarray(gif.convert("RGB")).astype(int)
        durations.append(gif.info["duration"])
        corner = rgb[1:3, rgb.shape[1] // 2]  # the border's middle, top edge
        borders.append(bool(np.all(np.abs(corner - FAIL_BGR[::-1]) < 40)))
    frames = list(range(worst.anchor["init_frame"], N))
    assert gif.n_frames == len(frames)
    assert [frames[i] for i, b in enumerate(borders) if b] == [fail]  # a red border on the failure frame only
    assert durations[frames.index(fail)] > durations[0]  # and held longer


def test_a_2d_and_a_3d_failure_on_one_frame_are_both_marked(scored, tmp_path):
    root, (_, drift) = scored
    worst = worst_video({"test": json.loads(drift.read_text())["test"]})
    fail = worst.anchor["fail_2d_frame"]
    both = dataclasses.replace(worst, anchor={**worst.anchor, "fail_3d_frame": fail})
    marks = overlay_clip(root, both, tmp_path / "clip.gif", "drift")
    assert marks == [{"frame": fail, "kind": "2D failure"}, {"frame": fail, "kind": "3D failure"}]


def test_a_dataset_whose_config_lies_outside_its_videos_folder_gives_overlays(scored, tmp_path):
    """A config.yaml whose dir names the videos' folder elsewhere is a valid dataset (evaluate reads it)."""
    root, (_, drift) = scored
    elsewhere = tmp_path / "configs" / "config.yaml"
    elsewhere.parent.mkdir()
    shutil.copy(root / "config.yaml", elsewhere)
    worst = worst_video({"test": json.loads(drift.read_text())["test"]})
    assert {"frame": worst.anchor["fail_2d_frame"], "kind": "2D failure"} in overlay_clip(
        elsewhere, worst, tmp_path / "clip.gif", "drift")


def test_bad_result_files_are_one_line_errors(tmp_path, capsys):
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"test": {"rob_2d": 1.0, "cases": {}}}))
    assert main(["report", str(old), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "old.json: schema_version None, expected 2" in err
    (tmp_path / "junk.json").write_text("{")
    assert main(["report", str(tmp_path / "junk.json"), "--out", str(tmp_path / "r")]) == 2
    assert "junk.json: not a result file" in capsys.readouterr().err
    assert not (tmp_path / "r" / "index.html").exists()
    before = old.read_text()
    assert main(["report", str(old), "--out", str(old)]) == 2  # the file is read, and refused, before --out is
    assert "old.json: schema_version None" in capsys.readouterr().err and old.read_text() == before


def test_out_must_be_a_folder_and_the_dataset_must_hold_the_videos(scored, tmp_path, capsys):
    root, results = scored
    (tmp_path / "file").write_text("x")
    assert main(["report", *map(str, results), "--out", str(tmp_path / "file")]) == 2
    assert "--out must be a folder" in capsys.readouterr().err
    other = write_dataset(tmp_path / "other", {("case_9", "1"): ([moving_gt(10)], [[0]])})
    assert main(["report", *map(str, results), "--out", str(tmp_path / "r"), "--dataset", str(other)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no video test/case_" in err and "is --dataset the dataset" in err


def test_out_may_not_be_a_folder_synthsurg_did_not_write(scored, tmp_path, capsys):
    _, results = scored
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "index.html").write_text("<html>my own page</html>")
    (mine / "img").mkdir()
    (mine / "img" / "test_cases.png").write_bytes(b"mine")
    assert main(["report", *map(str, results), "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds no synthsurg report" in err
    assert (mine / "index.html").read_text() == "<html>my own page</html>"
    assert (mine / "img" / "test_cases.png").read_bytes() == b"mine"
    (tmp_path / "empty").mkdir()  # an empty folder, and a report written before, may be written (again)
    assert main(["report", *map(str, results), "--out", str(tmp_path / "empty")]) == 0
    assert main(["report", *map(str, results), "--out", str(tmp_path / "empty")]) == 0


def test_points_results_give_the_tapvid_section(tmp_path):
    from tests.points.toy_tracks import write_toy_points

    root = write_toy_points(tmp_path / "ds", n=12, videos=(("case_1", "1"), ("case_2", "1")))
    outs = []
    for tracker in ("points-oracle", "points-static"):
        out = tmp_path / f"{tracker}.json"
        assert main(["points", str(root), "--tracker", tracker, "--json", str(out), "--quiet", "--jobs", "1"]) == 0
        outs.append(out)
    d = json.loads(outs[0].read_text())
    assert d["tissue"]["overall"]["aj"] == d["overall"]["aj"] == 1.0  # every toy track is on the tissue
    page, _ = build_report(outs, tmp_path / "rep")
    text = page.read_text()
    for name in ("points_curves.png", "points_aj_groups.png", "points_tissue.png"):
        assert f"img/{name}" in text
    assert "points-static" in text and "<th>AJ tissue</th>" in text


def test_a_lost_point_is_marked_in_the_points_overlay(tmp_path):
    """Toy tracks (96x64 px, 4 tracks, 1 px per frame): the predictions are exact but track 1 jumps 30 px
    right from frame 5 (80 px at 256x256, past 16) and track 2 is called occluded from frame 8 while
    visible; track 3 is 5 px off from frame 2 (13.3 px at 256x256: not lost)."""
    from synthsurg.points import score as ps
    from tests.points.toy_tracks import toy_tracks, write_toy_points

    root = write_toy_points(tmp_path / "ds", n=12)
    gt = toy_tracks(12)
    pred = {"points_left": gt["points_left"].astype(np.float64), "occluded_left": gt["occluded_left"].copy()}
    pred["points_left"][1, 5:, 0] += 30
    pred["occluded_left"][2, 8:] = True
    pred["points_left"][3, 2:, 0] += 5
    ps.write_predictions(tmp_path / "p.npz", {"case_1/1": pred})
    out = tmp_path / "s.json"
    assert main(["points", str(root), "--predictions", str(tmp_path / "p.npz"), "--json", str(out)]) == 0
    w = json.loads(out.read_text())["worst_video"]
    assert lost_frames(w, gt["points_left"], gt["occluded_left"], 96, 64).tolist() == [-1, 5, 8, -1]
    page, marks = build_report([out], tmp_path / "rep", root)
    assert marks["s"] == [{"frame": 5, "kind": "1 point lost"}, {"frame": 8, "kind": "1 point lost"}]
    assert 'src="img/points_overlay_0.gif"' in page.read_text()
    gif = Image.open(tmp_path / "rep" / "img" / "points_overlay_0.gif")
    borders = []
    for i in range(gif.n_frames):
        gif.seek(i)
        rgb = np.asarray(gif.convert("RGB")).astype(int)
        borders.append(bool(np.all(np.abs(rgb[1:3, rgb.shape[1] // 2] - FAIL_BGR[::-1]) < 40)))
    assert gif.n_frames == 12 and [i for i, b in enumerate(borders) if b] == [5, 8]


# ---------------------------------------------------------------------------------------------- browser


def chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        message = "chromium is not installed (Debian: apt-get install chromium)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{message}, and CI=true: CI must install it", pytrace=False)
        pytest.skip(f"{message}; with CI=true this fails")
    return found


def open_in_chromium(page, tmp_path, *extra):
    """Headless Chromium on the page: (the DOM after its scripts ran, the browser's log)."""
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'chromium-profile'}", "--enable-logging=stderr", "--v=0",
             "--virtual-time-budget=5000", *extra]
    run = subprocess.run([chromium(), *flags, page.resolve().as_uri()], capture_output=True, text=True, timeout=120)
    return run.stdout, run.stderr


def self_check(dom: str) -> tuple[str, str]:
    body = re.search(r"<body([^>]*)>", dom).group(1)
    return re.search(r'data-images="([^"]*)"', body).group(1), re.search(r'data-errors="([^"]*)"', body).group(1)


def test_the_page_loads_in_a_browser_with_every_image_and_no_error(scored, tmp_path):
    root, results = scored
    page, _ = build_report(results, tmp_path / "rep", root)
    n_images = len(re.findall(r"<img ", page.read_text()))
    dom, log = open_in_chromium(page, tmp_path, "--dump-dom")
    assert self_check(dom) == (f"{n_images}/{n_images}", "0")
    assert not re.search(r"CONSOLE.*(error|Uncaught)", log, re.IGNORECASE), log
    shot = tmp_path / "shot.png"
    open_in_chromium(page, tmp_path, f"--screenshot={shot}", "--window-size=1280,4000")
    assert Image.open(shot).size == (1280, 4000)


def test_the_browser_check_sees_a_broken_image(scored, tmp_path):
    """Positive control: the same page with one figure missing reports it."""
    root, results = scored
    page, _ = build_report(results, tmp_path / "rep", None)
    n_images = len(re.findall(r"<img ", page.read_text()))
    (tmp_path / "rep" / "img" / "test_cases.png").unlink()
    dom, _ = open_in_chromium(page, tmp_path, "--dump-dom")
    assert self_check(dom) == (f"{n_images - 1}/{n_images}", "1")
