"""`python -m synthsurg points`: queries, the predictions file, every metric on hand-made arrays, and the
command's table, JSON and exit codes."""

import json
import math

import numpy as np
import pytest

from synthsurg.cli import main
from synthsurg.errors import InputError
from synthsurg.points import score as ps
from synthsurg.points.metrics import tapvid_metrics
from tests.points.toy_tracks import H, W, toy_tracks, write_toy_points

Q = np.array([[1.0, 0, 0, -47.5], [0, 1, 0, -31.5], [0, 0, 0, 100.0], [0, 0, 1 / 5.0, 0]])  # f 100 px, B 5 mm


def exact(gt, right=True):
    out = {"points_left": gt["points_left"].astype(np.float64).copy(), "occluded_left": gt["occluded_left"].copy()}
    if right:
        out["points_right"] = gt["points_right"].astype(np.float64).copy()
    return out


def score(gt, pred, mode="first", native_px=True):
    return ps.score_video(gt, pred, mode, native_wh_px=(W, H), native_px=native_px, q_matrix=Q).metrics


# ------------------------------------------------------------------------------------------------ queries


def test_queries_first_and_strided():
    occ = np.ones((3, 12), bool)
    occ[0, 2:] = False  # first visible on 2
    occ[1, [0, 5, 6, 10]] = False
    # track 2 never visible: no query
    q = ps.queries(occ, "first")
    assert q.track.tolist() == [0, 1] and q.frame.tolist() == [2, 0] and q.n_rows == 3 and q.rows.tolist() == [0, 1]
    s = ps.queries(occ, "strided")  # frames 0, 5, 10; by frame, then track
    assert list(zip(s.frame.tolist(), s.track.tolist())) == [(0, 1), (5, 0), (5, 1), (10, 0), (10, 1)]
    assert s.n_rows == 5 and s.rows.tolist() == [0, 1, 2, 3, 4]
    with pytest.raises(InputError, match="mode"):
        ps.queries(occ, "last")


def test_query_points_are_the_gt_left_positions_as_t_y_x():
    gt = toy_tracks(10)
    q = ps.queries(gt["occluded_left"], "strided")
    tyx = ps.query_points_tyx(gt, q)
    assert tyx[0].tolist() == [0, 14, 20] and tyx[len(gt["face"])].tolist() == [5, 14, 25]


# ------------------------------------------------------------------------------------------------ 3D


def test_triangulation_inverts_the_gt_3d_and_refuses_non_positive_disparity():
    gt = toy_tracks(5)
    p3 = ps.gt_points_3d(Q, gt["points_left"], gt["depth_mm"])
    assert np.allclose(p3[..., 2], 50.0)
    assert np.allclose(ps.triangulate(Q, gt["points_left"], gt["points_right"]), p3)
    assert p3[0, 1, 0] - p3[0, 0, 0] == pytest.approx(0.5)  # 1 px at 50 mm, f 100 px
    same = ps.triangulate(Q, [[30.0, 20.0], [30.0, 20.0]], [[30.0, 20.0], [31.0, 20.0]])
    assert np.all(np.isinf(same))
    assert np.all(np.isnan(ps.triangulate(Q, [[np.nan, 20.0]], [[30.0, 20.0]])))


# ------------------------------------------------------------------------------------------------ metrics


@pytest.mark.parametrize("mode", ["first", "strided"])
def test_exact_predictions_score_one_everywhere(mode):
    gt = toy_tracks(20, occluded={1: range(4, 9), 2: range(0, 3)})
    pred = exact(gt)
    if mode == "strided":
        q = ps.queries(gt["occluded_left"], mode)
        pred = {k: v[q.track] for k, v in pred.items()}
        pred["occluded_left"] = gt["occluded_left"][q.track]
    m = score(gt, pred, mode, native_px=False)
    for k in ("aj", "delta_avg", "oa", "stir_2d_nearest", "stir_2d_identity", "delta_avg_3d", "stir_3d_nearest",
              "stir_3d_identity"):
        assert m[k] == pytest.approx(1.0), k


def test_static_prediction_by_hand_at_256_and_native():
    """Tracks move 1 px per frame; predicting the query point forever misses by t px on frame t."""
    n = 20
    gt = toy_tracks(n)
    pred = exact(gt)
    pred["points_left"][:] = pred["points_left"][:, :1]
    pred["points_right"][:] = pred["points_right"][:, :1]
    scored = n - 1
    m = score(gt, pred, native_px=True)
    within = [min(thr - 1, scored) for thr in (1, 2, 4, 8, 16)]  # t < thr for t = 1..19
    assert m["delta_avg"] == pytest.approx(np.mean(within) / scored)
    assert m["aj"] == pytest.approx(np.mean([c / (2 * scored - c) for c in within]))  # FP: the misses
    assert m["oa"] == 1.0 and m["pts_within_2"] == pytest.approx(1 / scored)
    # end error 19 px: within STIR's 32 and 64 only, for both matchings (the tracks are 12 px apart vertically)
    assert m["stir_2d_identity"] == pytest.approx(2 / 5) and m["stir_2d_nearest"] == pytest.approx(2 / 5)
    # 3D: 0.5 t mm; <= 2, 4, 8, 16, 32 mm holds for t <= 4, 8, 16, 32, 32
    assert m["delta_avg_3d"] == pytest.approx(np.mean([4, 8, 16, 19, 19]) / scored)
    assert m["stir_3d_identity"] == pytest.approx(2 / 5)  # 9.5 mm at the end: <= 16 and 32 only
    assert m["stir_3d_nearest"] == pytest.approx(2 / 5)


def test_stir_canvas_scores_are_in_the_challenges_1280x1024_pixels():
    """The toy's 96x64 view fills the canvas's width: s = 1280 / 96 = 13.33, so an end point 1 native px off
    is 13.3 canvas px off (within 16, 32 and 64 only), and the static prediction's 19 px are 253 px."""
    gt = toy_tracks(20)
    pred = exact(gt, right=False)
    pred["points_left"][:, -1, 0] += 1.0
    m = score(gt, pred)
    assert m["stir_2d_identity"] == 1.0 and m["stir_2d_nearest"] == 1.0  # 1 px <= 4 px
    assert m["stir_2d_canvas_identity"] == pytest.approx(3 / 5) and m["stir_2d_canvas_nearest"] == pytest.approx(3 / 5)
    assert m["stir_2d_canvas_identity_delta_8"] == 0.0 and m["stir_2d_canvas_identity_delta_16"] == 1.0
    pred["points_left"][:] = pred["points_left"][:, :1]
    m = score(gt, pred)
    assert m["stir_2d_identity"] == pytest.approx(2 / 5) and m["stir_2d_canvas_identity"] == 0.0
    assert m["stir_2d_canvas_nearest"] == 0.0  # the next track's end is 12 native px (160 canvas px) away


def test_256_rescaling_is_native_scoring_of_rescaled_tracks():
    rng = np.random.default_rng(1)
    gt = toy_tracks(12, occluded={2: range(5, 8)})
    pred = exact(gt, right=False)
    pred["points_left"] += rng.normal(0, 2, pred["points_left"].shape)
    scale = np.array([256 / W, 256 / H])
    gt256 = {**gt, "points_left": gt["points_left"] * scale}
    pred256 = {**pred, "points_left": pred["points_left"] * scale}
    m, m256 = score(gt, pred, native_px=False), score(gt256, pred256, native_px=True)
    for k in ("aj", "delta_avg", "oa", "jaccard_4", "pts_within_8"):
        assert m[k] == pytest.approx(m256[k]), k
    assert m["aj"] != score(gt, pred, native_px=True)["aj"]
    assert m["stir_2d_identity"] == score(gt, pred, native_px=True)["stir_2d_identity"]  # STIR: native px always


def test_matches_tapvid_metrics_directly():
    rng = np.random.default_rng(3)
    gt = toy_tracks(15, occluded={0: range(0, 4), 3: range(6, 15)})
    pred = exact(gt, right=False)
    pred["points_left"] += rng.normal(0, 3, pred["points_left"].shape)
    pred["occluded_left"] = rng.random(pred["occluded_left"].shape) < 0.2
    m = score(gt, pred, native_px=False)
    q = ps.queries(gt["occluded_left"], "first")
    ref = tapvid_metrics(ps.query_points_tyx(gt, q)[None], gt["occluded_left"][None], gt["points_left"][None],
                         pred["occluded_left"][None], pred["points_left"][None], "first", native_wh_px=(W, H))
    assert m["aj"] == pytest.approx(ref["average_jaccard"][0]) and m["oa"] == pytest.approx(ref["occlusion_accuracy"][0])
    assert m["delta_avg"] == pytest.approx(ref["average_pts_within_thresh"][0])
    assert "delta_avg_3d" not in m and "stir_3d_nearest" not in m  # no points_right: no 3D


def test_swapped_end_points_identity_versus_nearest():
    gt = toy_tracks(10)
    pred = exact(gt)
    pred["points_left"][[0, 1], -1] = pred["points_left"][[1, 0], -1]
    m = score(gt, pred)
    assert m["stir_2d_nearest"] == 1.0  # 12 px apart: identity misses 4 and 8 px
    assert m["stir_2d_identity"] == pytest.approx((2 * 3 / 5 + 2 * 1) / 4)


def test_end_points_only_of_tracks_visible_on_the_last_frame():
    gt = toy_tracks(10, occluded={0: range(8, 10)})
    pred = exact(gt)
    pred["points_left"][0, -1] += 100  # track 0 is hidden at the end: not an end point
    m = score(gt, pred)
    assert m["n_end_points_2d"] == 3 and m["stir_2d_identity"] == 1.0 and m["stir_2d_nearest"] == 1.0


def test_overall_means_tapvid_and_pools_stir():
    gt_a, gt_b = toy_tracks(10), toy_tracks(10, xs=(20.0,), ys=(14.0,))
    pa, pb = exact(gt_a), exact(gt_b)
    pb["points_left"][0, 1:, 0] += 100  # video b: its one track fails everywhere
    va = ps.score_video(gt_a, pa, native_wh_px=(W, H), q_matrix=Q, name="a")
    vb = ps.score_video(gt_b, pb, native_wh_px=(W, H), q_matrix=Q, name="b")
    total = ps.overall([va, vb])
    assert total["aj"] == pytest.approx((1 + 0) / 2)  # the mean of per-video values
    assert total["stir_2d_identity"] == pytest.approx(4 / 5)  # 4 + 1 end points pooled, 4 hit
    assert total["n_queries"] == 5


# ------------------------------------------------------------------------------------------------ bad input


def test_bad_predictions_are_refused():
    gt = toy_tracks(10)
    with pytest.raises(InputError, match=r"points_left: shape \(4, 9, 2\), expected \(4, 10, 2\)"):
        score(gt, {**exact(gt), "points_left": exact(gt)["points_left"][:, :9]})
    with pytest.raises(InputError, match="missing occluded_left"):
        score(gt, {"points_left": exact(gt)["points_left"]})
    with pytest.raises(InputError, match="bool"):
        score(gt, {**exact(gt), "occluded_left": np.full((4, 10), 0.5)})
    nan = exact(gt)
    nan["points_left"][2, 5] = np.nan
    with pytest.raises(InputError, match="non-finite coordinates at row 2, frame 5"):
        score(gt, nan)
    nan["occluded_left"][2, 5] = True  # predicted occluded: NaN is fine
    assert score(gt, nan)["n_queries"] == 4
    right = exact(gt)
    right["points_right"][1, 0] = np.nan  # on the query frame: fine
    score(gt, right)
    right["points_right"][1, 3] = np.inf
    with pytest.raises(InputError, match="points_right: non-finite coordinates at row 1, frame 3"):
        score(gt, right)


def test_strided_row_count_is_named():
    gt = toy_tracks(10)
    with pytest.raises(InputError, match="Q strided queries"):
        score(gt, exact(gt), "strided")


def test_nan_where_occluded_counts_as_a_miss():
    gt = toy_tracks(10)
    pred = exact(gt)
    pred["points_left"][:, -1] = np.nan
    pred["occluded_left"][:, -1] = True
    m = score(gt, pred)
    assert m["stir_2d_identity"] == 0.0 and m["stir_2d_nearest"] == 0.0 and m["oa"] == pytest.approx(8 / 9)


# ------------------------------------------------------------------------------------------------ command


@pytest.fixture
def toy(tmp_path):
    return write_toy_points(tmp_path / "ds", n=12, videos=(("case_1", "1"), ("case_2", "1")),
                            occluded={1: range(3, 6)})


def predictions_file(path, per_video):
    ps.write_predictions(path, per_video)
    return path


def test_predictions_file_scores_and_writes_json(toy, tmp_path, capsys):
    gt = toy_tracks(12, occluded={1: range(3, 6)})
    f = predictions_file(tmp_path / "p.npz", {"case_1/1": exact(gt), "case_2/1": exact(gt)})
    out = tmp_path / "s.json"
    assert main(["points", str(toy), "--predictions", str(f), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "case_2/1" in text and "overall" in text and "STIR2D nn" in text and "STIR3D id" in text
    d = json.loads(out.read_text())
    assert set(d["videos"]) == {"case_1/1", "case_2/1"} and d["mode"] == "first" and d["tapvid_pixels"] == "256x256"
    for k in ("aj", "delta_avg", "oa", "stir_2d_nearest", "stir_2d_identity", "delta_avg_3d", "stir_3d_nearest",
              "stir_3d_identity"):
        assert d["overall"][k] == pytest.approx(1.0), k
    assert d["tracker_errors"] == []


def test_the_json_keeps_the_worst_videos_predicted_tracks(toy, tmp_path):
    """case_2/1 is the worse video (its track 2 stays put); 2 of its 4 queries are kept: tracks 0 and 3
    (evenly spaced), each from frame 0, with its predicted positions (NaN as null) and occlusion."""
    gt = toy_tracks(12)
    bad = exact(gt, right=False)
    bad["points_left"][2] = bad["points_left"][2, 0]
    bad["points_left"][3, 5] = np.nan
    bad["occluded_left"][3, 5:7] = True
    f = predictions_file(tmp_path / "p.npz", {"case_1/1": exact(gt, right=False), "case_2/1": bad})
    out = tmp_path / "s.json"
    assert main(["points", str(toy), "--predictions", str(f), "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["schema_version"] == 3
    w = ps.worst_video([ps.VideoScore(n, m, ()) for n, m in d["videos"].items()],
                       {"case_1/1": exact(gt), "case_2/1": bad}, {"case_1/1": gt, "case_2/1": gt}, "first", k=2)
    assert w == d["worst_video"] | {"track": [0, 3], "query_frame": [0, 0], "points_left": w["points_left"],
                                    "occluded_left": w["occluded_left"]}
    assert w["video"] == "case_2/1" and w["aj"] == d["videos"]["case_2/1"]["aj"] < 1.0
    assert w["points_left"][0] == [[20.0 + t, 14.0] for t in range(12)]
    assert w["points_left"][1][4:7] == [[24.0, 50.0], None, [26.0, 50.0]]
    assert w["occluded_left"][1] == [0] * 5 + [1, 1] + [0] * 5
    assert d["worst_video"]["track"] == [0, 1, 2, 3]  # the default keeps up to 64: all 4


def test_predictions_without_right_view_give_no_3d(toy, tmp_path, capsys):
    gt = toy_tracks(12, occluded={1: range(3, 6)})
    f = predictions_file(tmp_path / "p.npz", {"case_1/1": exact(gt, False), "case_2/1": exact(gt, False)})
    assert main(["points", str(toy), "--predictions", str(f), "--native-px"]) == 0
    assert "STIR3D" not in capsys.readouterr().out


@pytest.mark.parametrize("case, message", [
    ("missing-video", "no predictions for video case_2/1"),
    ("unknown-video", "predictions for 'case_9/1', which is not a video of the dataset"),
    ("bad-key", "is not CASE/VIDEO/FIELD"),
    ("shape", "case_2/1/occluded_left: shape (4, 11), expected (4, 12)"),
    ("nan", "case_1/1/points_left: non-finite coordinates at row 0, frame 7"),
    ("right-for-some", "points_right given for case_1/1 but not for case_2/1"),
])
def test_bad_predictions_file_is_one_line_exit_2(toy, tmp_path, capsys, case, message):
    gt = toy_tracks(12, occluded={1: range(3, 6)})
    per = {"case_1/1": exact(gt), "case_2/1": exact(gt)}
    if case == "missing-video":
        del per["case_2/1"]
    elif case == "unknown-video":
        per["case_9/1"] = exact(gt)
    elif case == "bad-key":
        per["case_1/1"]["tracks"] = np.zeros(3)
    elif case == "shape":
        per["case_2/1"]["occluded_left"] = per["case_2/1"]["occluded_left"][:, :11]
    elif case == "nan":
        per["case_1/1"]["points_left"][0, 7, 1] = np.nan
    elif case == "right-for-some":
        del per["case_2/1"]["points_right"]
    f = predictions_file(tmp_path / "p.npz", per)
    assert main(["points", str(toy), "--predictions", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_dataset_without_tracks_or_predictions_file(tmp_path, capsys, tiny_dataset):
    assert main(["points", str(tiny_dataset), "--tracker", "points-static"]) == 2
    assert "tracks.npz: file not found" in capsys.readouterr().err
    toy = write_toy_points(tmp_path / "ds2", n=5)
    assert main(["points", str(toy), "--predictions", str(tmp_path / "none.npz")]) == 2
    assert "none.npz: file not found" in capsys.readouterr().err


def test_tracker_predictions_round_trip_through_the_file(toy, tmp_path):
    saved, a, b = tmp_path / "p.npz", tmp_path / "a.json", tmp_path / "b.json"
    assert main(["points", str(toy), "--tracker", "points-static", "--save-predictions", str(saved),
                 "--json", str(a), "--quiet"]) == 0
    assert main(["points", str(toy), "--predictions", str(saved), "--json", str(b)]) == 0
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    assert ja["videos"] == jb["videos"] and ja["overall"] == jb["overall"]
    assert not math.isclose(ja["overall"]["aj"], 1.0)


class Raising:
    def __init__(self, im_left, im_right, query_points_left):
        self.q = np.asarray(query_points_left, float)
        self.n = 0

    def update(self, im_left, im_right):
        self.n += 1
        if self.n == 3:
            raise RuntimeError("boom")
        return self.q, np.ones(len(self.q), bool)


class Garbage(Raising):
    def update(self, im_left, im_right):
        return self.q[:1], np.ones(len(self.q), bool)


@pytest.mark.parametrize("cls, message", [("Raising", "raised: RuntimeError: boom"),
                                          ("Garbage", "returned garbage: points_left has shape (1, 2)")])
def test_a_failing_tracker_is_one_line_exit_3_and_scored_as_failed(tmp_path, capsys, cls, message):
    toy = write_toy_points(tmp_path / "ds", n=8)
    out = tmp_path / "s.json"
    assert main(["points", str(toy), "--tracker", f"tests.points.test_score:{cls}", "--json", str(out),
                 "--quiet", "--native-px"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "scored as failed from there" in err[0], err
    d = json.loads(out.read_text())
    assert len(d["tracker_errors"]) == 1
    # predicted occluded from the failure on (frame 3 for Raising, 1 for Garbage): OA = frames before / 7
    ok_frames = 2 if cls == "Raising" else 0
    assert d["overall"]["oa"] == pytest.approx(ok_frames / 7)
    assert d["overall"]["stir_2d_identity"] == 0.0


def test_points_command_does_not_need_the_renderer(tmp_path):
    import subprocess
    import sys

    toy = write_toy_points(tmp_path / "ds", n=6)
    code = ("import sys; sys.modules['mitsuba'] = None; sys.modules['drjit'] = None; sys.modules['trimesh'] = None\n"
            "from synthsurg.cli import main\n"
            f"raise SystemExit(main(['points', {str(toy)!r}, '--tracker', 'points-lk', '--quiet']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "overall" in r.stdout


def test_overall_3d_is_over_the_videos_that_have_a_right_view():
    gt = toy_tracks(10)
    with_right = ps.score_video(gt, exact(gt), native_wh_px=(W, H), q_matrix=Q, name="a")
    pred = exact(gt, right=False)
    pred["points_left"][:, 1:, 0] += 100
    without = ps.score_video(gt, pred, native_wh_px=(W, H), q_matrix=Q, name="b")
    total = ps.overall([with_right, without])
    assert total["delta_avg_3d"] == 1.0 and total["stir_3d_identity"] == 1.0 and total["n_end_points_3d"] == 4
    assert total["aj"] == pytest.approx(0.5) and total["stir_2d_identity"] == pytest.approx(0.5)
    assert "STIR3D id" in ps.table([with_right, without], total, "first", False).splitlines()[1]
    assert "-" in ps.table([with_right, without], total, "first", False).splitlines()[4]


@pytest.mark.parametrize("mode", ["first", "strided"])
def test_tissue_only_scores_leave_the_tools_tracks_out(tmp_path, mode):
    """Four tracks, the last two on a tool (shape 2): predicted exactly on the tissue, 100 px off on the tool.
    Over all tracks AJ is the mean of 1 and 0 per frame (0.5); over the tissue alone it is 1."""
    gt = toy_tracks(12)
    gt["shape"] = np.array([0, 0, 2, 2], np.int8)
    q = ps.queries(gt["occluded_left"], mode)
    pred = {"points_left": gt["points_left"][q.track].astype(np.float64), "occluded_left": gt["occluded_left"][q.track]}
    tool_rows = q.track >= 2
    pred["points_left"][tool_rows, :, 0] += 100.0
    pred["points_left"][np.arange(len(q)), q.frame] = gt["points_left"][q.track, q.frame]  # the query points
    video = ps.PointsVideo("case_1/1", tmp_path, W, H, "horizontal", tmp_path / "v.mp4", None, Q, gt)
    tissue = ps.tissue_scores(video, pred, mode, native_px=True)
    assert tissue["aj"] == 1.0 and tissue["delta_avg"] == 1.0 and tissue["oa"] == 1.0
    everything = ps.score_video(gt, pred, mode, native_wh_px=(W, H), native_px=True).metrics
    assert everything["delta_avg"] == pytest.approx(0.5)


def test_the_tissue_overall_is_the_mean_over_the_videos_with_a_tissue_query(tmp_path):
    """Video c has tracks on a tool only: its tissue scores are all NaN, and the overall is the mean of a
    (1.0) and b (0.5) over those two, not NaN."""
    gt = toy_tracks(12)
    gt["shape"] = np.full(len(gt["shape"]), 2, np.int8)
    q = ps.queries(gt["occluded_left"], "first")
    pred = {"points_left": gt["points_left"][q.track].astype(np.float64), "occluded_left": gt["occluded_left"][q.track]}
    video = ps.PointsVideo("case_1/3", tmp_path, W, H, "horizontal", tmp_path / "v.mp4", None, Q, gt)
    tool_only = ps.tissue_scores(video, pred, "first", native_px=True)
    assert all(math.isnan(v) for v in tool_only.values())
    tissue = {"a": dict.fromkeys(ps.TISSUE_KEYS, 1.0), "b": dict.fromkeys(ps.TISSUE_KEYS, 0.5), "c": tool_only}
    out = ps.to_json([], {}, "first", True, "tracker x", tissue=tissue)["tissue"]
    assert out["overall"]["aj"] == 0.75 and out["overall"]["delta_avg"] == 0.75 and out["overall"]["n_videos"] == 2
    assert out["videos"]["c"]["aj"] is None
    none = ps.to_json([], {}, "first", True, "tracker x", tissue={"c": tool_only})["tissue"]["overall"]
    assert none["aj"] is None and none["n_videos"] == 0
