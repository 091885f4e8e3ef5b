"""examples/pretrain: the point-tracking pretraining study (head, statistics, objectives, the smoke study,
resume, the GT-free self-supervised loader, the checkpoints as a `points` tracker)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import require

torch = require("torch")

from examples.pretrain import objectives as ob  # noqa: E402
from examples.pretrain import stats  # noqa: E402
from examples.pretrain.data import read_frames_left, read_labelled, video_folders  # noqa: E402
from examples.pretrain.model import (Encoder, HeadConfig, RECEPTIVE_FIELD_PX, STRIDE_PX, head_step,  # noqa: E402
                                     load_checkpoint, n_parameters, soft_argmax, window_offsets_px)
from examples.pretrain.study import SMOKE, Study, main  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CHECKPOINTS = ROOT / "examples" / "pretrain" / "checkpoints"


# --------------------------------------------------------------------------------------------------
# head


def test_soft_argmax_of_a_hand_made_window():
    off = window_offsets_px(1)  # 3x3 cells, row-major (dy, dx) in {-4, 0, 4} px
    w = np.zeros(9)
    w[5], w[3], w[1] = 0.5, 0.25, 0.25  # (dx, dy) = (4, 0), (-4, 0), (0, -4)
    t = 0.1
    with np.errstate(divide="ignore"):
        sim = torch.tensor(t * np.log(w), dtype=torch.float32)
    got = soft_argmax(sim, off, t).numpy()
    np.testing.assert_allclose(got, [0.5 * 4 - 0.25 * 4, -0.25 * 4], atol=1e-6)  # (1, -1)


def test_head_step_finds_a_marked_cell_in_pixel_coordinates():
    """A one-hot feature at cell (row 5, col 6) is pixel (24, 20); a query of that feature started one
    cell up and left lands there, and its best similarity is 1; started half a cell off (y 22), the
    window's samples straddle it (the correlation map is sampled bilinearly at whole-cell offsets from
    the last position): the best is 0.5, at y 18 and 22 alike, so the soft-argmax ends between them."""
    feat = torch.zeros(2, 12, 16)
    feat[1] = 1.0
    feat[:, 5, 6] = torch.tensor([1.0, 0.0])
    q = torch.tensor([[1.0, 0.0]])
    cfg = HeadConfig(temperature=0.01, radius_cells=3)
    new, best = head_step(feat, q, torch.tensor([[20.0, 16.0]]), cfg)
    np.testing.assert_allclose(new.numpy(), [[24.0, 20.0]], atol=1e-3)
    assert float(best[0]) == pytest.approx(1.0)
    new, best = head_step(feat, q, torch.tensor([[24.0, 22.0]]), cfg)
    np.testing.assert_allclose(new.numpy(), [[24.0, 20.0]], atol=1e-3)
    assert float(best[0]) == pytest.approx(0.5)


def test_encoder_size_stride_and_receptive_field():
    net = Encoder()
    assert 90_000 <= n_parameters(net) <= 120_000
    x = torch.zeros(1, 3, 64, 80)
    assert net(x).shape == (1, 64, 64 // STRIDE_PX, 80 // STRIDE_PX)
    # receptive field: a pixel change reaches cell (8, 8) (pixel 32) only within 13 px
    base = net(x)[0, :, 8, 8]
    for d, reaches in ((13, True), (14, False)):
        y = x.clone()
        y[0, :, 32, 32 + d] = 1.0
        assert (not torch.allclose(net(y)[0, :, 8, 8], base)) == reaches
    assert RECEPTIVE_FIELD_PX == 27


def test_interior_features_carry_no_position():
    """The random walk's nodes: shifting the crop by one cell shifts the interior features by one cell,
    exactly, so a node's place in the crop tells nothing (the identity shortcut is blocked)."""
    torch.manual_seed(0)
    net = Encoder().eval()
    img = torch.rand(1, 3, 100, 100)
    a = net(img[:, :, :96, :96])[0]
    b = net(img[:, :, 4:100, 4:100])[0]
    s = ob.interior_cells(96)
    inner = slice(s.start + 1, s.stop)
    shifted = slice(s.start, s.stop - 1)
    torch.testing.assert_close(a[:, inner, inner], b[:, shifted, shifted], atol=1e-5, rtol=1e-5)


def test_random_walk_loss_of_constant_features_is_log_n(monkeypatch):
    """All nodes alike: every transition is uniform, every round trip too, the loss is log(nodes)."""
    monkeypatch.setattr(ob, "CRW_EDGE_DROPOUT", 0.0)

    class Constant(torch.nn.Module):
        def forward(self, x):
            return torch.ones(x.shape[0], 8, x.shape[2] // 4, x.shape[3] // 4) / math.sqrt(8)

    clips = torch.rand(2, 4, 3, 96, 96)
    n_nodes = len(range(*ob.interior_cells(96).indices(24))) ** 2  # 17 x 17
    loss = ob.crw_loss(Constant(), clips, np.random.default_rng(0))
    assert float(loss) == pytest.approx(math.log(n_nodes), rel=1e-5)


def test_warp_field_without_randomness_is_the_identity_grid():
    src = ob.warp_field(5, 7, np.random.default_rng(0), rotation_deg=0, scale=0, shift_px=0, elastic_px=0)
    ys, xs = np.mgrid[0:5, 0:7]
    np.testing.assert_allclose(src, np.stack([xs, ys], -1), atol=1e-5)


def test_apply_warp_of_a_known_shift():
    """Source positions shifted by (+3, -1) px: warped[y, x] = frame[y - 1, x + 3], black where that is outside."""
    frame = np.random.default_rng(1).integers(0, 256, (6, 9, 3), dtype=np.uint8)
    ys, xs = np.mgrid[0:6, 0:9].astype(np.float32)
    out = ob.apply_warp(frame, np.stack([xs + 3, ys - 1], -1))
    np.testing.assert_array_equal(out[1:, :6], frame[:5, 3:])
    assert not out[0].any() and not out[:, 6:].any()


def test_warp_pairs_put_each_point_on_the_same_content():
    """Each pair's source frame at its source points (bilinear) matches the warped frame at the warped
    points (integer pixels), to the warp's uint8 rounding."""
    rng = np.random.default_rng(2)
    frames = [rng.integers(0, 256, (3, 40, 56, 3), dtype=np.uint8)]
    for src_img, warped, p0, p1 in ob.warp_batch(frames, rng, 3):
        assert p0.shape == p1.shape == (ob.SUP_POINTS, 2) and not np.allclose(p0, p1)
        img = torch.from_numpy(src_img.astype(np.float32)).permute(2, 0, 1)
        g = torch.as_tensor(p0)
        grid = torch.stack([2 * g[:, 0] / (56 - 1) - 1, 2 * g[:, 1] / (40 - 1) - 1], -1)[None, None]
        at_src = torch.nn.functional.grid_sample(img[None], grid, align_corners=True)[0, :, 0].T.numpy()
        at_warped = warped[p1[:, 1].astype(int), p1[:, 0].astype(int)].astype(np.float32)
        np.testing.assert_allclose(at_warped, at_src, atol=0.51)


# --------------------------------------------------------------------------------------------------
# statistics


def test_seed_count_formula():
    assert stats.seeds_needed(0.02, 0.02) == 16  # ceil(15.7)
    assert stats.seeds_needed(0.01, 0.02) == 4  # ceil(3.925)
    assert stats.seeds_needed(0.0) == 1
    with pytest.raises(ValueError):
        stats.seeds_needed(0.01, 0.0)


def test_bootstrap_of_a_constant_difference_is_exact():
    rng = np.random.default_rng(1)
    b = rng.random((3, 50))
    est, lo, hi = stats.difference(b[:1] + 0.1, b[:1])  # one seed each: only videos resampled
    assert (est, lo, hi) == pytest.approx((0.1, 0.1, 0.1))


def test_bootstrap_ci_of_a_proportion():
    """Videos scoring 0 or 1, half each, one seed: the mean is 0.5 and the 95 % CI is about
    0.5 +- 1.96 sqrt(0.25 / V)."""
    v = 400
    a = np.array([[0.0, 1.0] * (v // 2)])
    est, lo, hi = stats.bootstrap([a], lambda x: x)
    half = 1.96 * math.sqrt(0.25 / v)
    assert est == pytest.approx(0.5)
    assert lo == pytest.approx(0.5 - half, abs=0.01) and hi == pytest.approx(0.5 + half, abs=0.01)


def test_bootstrap_resamples_seeds_too():
    """Identical videos, two seeds 0.2 apart: the spread comes from the seeds alone."""
    a = np.array([[0.4] * 10, [0.6] * 10])
    est, lo, hi = stats.bootstrap([a], lambda x: x)
    assert est == pytest.approx(0.5) and lo == pytest.approx(0.4) and hi == pytest.approx(0.6)


def test_share_of_the_supervised_gain():
    r = np.full((1, 20), 0.3)
    est, lo, hi = stats.share(r + 0.05, r + 0.2, r)
    assert (est, lo, hi) == pytest.approx((0.25, 0.25, 0.25))


# --------------------------------------------------------------------------------------------------
# the smoke study (what CI runs), resume, the GT-free loader, the checkpoint as a tracker


@pytest.fixture(scope="module")
def smoke(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("study") / "run"
    assert main(["--out", str(out), "--smoke", "--threads", "1"]) == 0
    return out


def test_smoke_study_writes_every_output(smoke):
    r = json.loads((smoke / "results.json").read_text())
    assert len(r["commits"]) == 1 and r["commits"][0] and (smoke / "results.md").is_file()
    for png in ("scaling", "ablations", "curves"):
        assert (smoke / f"pretraining_{png}.png").stat().st_size > 1000
    rows = r["rows"]
    assert rows["points-oracle"]["aj"][0] == pytest.approx(1.0)
    for rid in ("points-static", "points-lk", "lk-tuned", "dis", "farneback", "rlof", "identity", "random/train",
                "supervised/train", "selfsup/train", "warp/train", "warp/shift", "supervised/train/3steps",
                "warp/train/3steps"):
        assert 0.0 <= rows[rid]["aj"][0] <= 1.0, rid
    c = r["contrasts"]
    assert set(c["ablations (feature off - on)"]) == {"image formation", "instruments", "organs", "deformation",
                                                      "domain randomisation"}
    assert c["domain randomisation off - on at 3 steps"]["all"] is not None
    lo, hi = c["C2 supervised - random"]["all"][1:]
    assert lo <= c["C2 supervised - random"]["all"][0] <= hi
    assert set(r["real_clip_proxies"]) >= {"points-lk", "random", "selfsup", "supervised", "supervised (3 steps)",
                                          "warp (3 steps)"}
    specs = sorted(p.name for p in (smoke / "specs").glob("*.yaml"))
    assert len(specs) == 5 * len(SMOKE.train_presets)
    for name, _ in video_folders(smoke / "sets" / "test" / "rigid-cadaver"):
        assert name


def test_a_rerun_does_no_work(smoke, capsys):
    before = (smoke / "results.json").read_text()
    study = Study(smoke, SMOKE, real_clip=ROOT / "tests" / "format" / "real_clip")
    study.run()
    assert study.work_done == 0
    assert main(["--out", str(smoke), "--smoke", "--threads", "1"]) == 0
    assert "(0 steps run)" in capsys.readouterr().out
    assert json.loads((smoke / "results.json").read_text())["rows"] == json.loads(before)["rows"]


def test_the_published_tables_remake_from_the_published_steps(tmp_path):
    """examples/pretrain/results/: its step JSONs and plan alone (no renders, no models) give its
    results.json's rows and contrasts."""
    import shutil

    from examples.pretrain.report import write_report

    published = ROOT / "examples" / "pretrain" / "results"
    shutil.copytree(published / "steps", tmp_path / "steps")
    shutil.copyfile(published / "plan.json", tmp_path / "plan.json")
    r = json.loads(json.dumps(write_report(tmp_path), default=float))
    want = json.loads((published / "results.json").read_text())
    assert r["rows"] == want["rows"] and r["contrasts"] == want["contrasts"]
    assert (tmp_path / "results.md").read_text() == (published / "results.md").read_text()
    assert not (tmp_path / "checkpoints").exists()  # no models here: nothing exported


def test_each_checkpoint_is_the_best_seed_of_the_arms_best_row(tmp_path):
    """Hand-made rows: the 3000-step supervised row has the higher mean validation AJ (0.5 > 0.4), and its
    seed 1 the higher AJ in it; the known-warp arm beats the random walk for selfsup.pt."""
    from examples.pretrain.report import export_checkpoints

    def row(vals, seeds):
        return {"runs": [{"val_aj": v, "fit": {"checkpoint": f"m{v}.pt"}} for v in vals], "seeds": seeds}

    rows = {"random/train": row([0.1], [0]), "supervised/train": row([0.45, 0.35], [0, 1]),
            "supervised/train/3000steps": row([0.4, 0.6], [0, 1]), "selfsup/train": row([0.2], [0]),
            "warp/train": row([0.3, 0.31], [0, 1]), "warp/train/2pp": row([0.9], [0])}
    (tmp_path / "models").mkdir()
    for v in (0.1, 0.6, 0.31):
        (tmp_path / "models" / f"m{v}.pt").write_bytes(str(v).encode())
    assert export_checkpoints(tmp_path, rows) == {"random": "random/train s0", "selfsup": "warp/train s1",
                                                  "supervised": "supervised/train/3000steps s1"}
    for name, v in (("random", 0.1), ("selfsup", 0.31), ("supervised", 0.6)):
        assert (tmp_path / "checkpoints" / f"{name}.pt").read_bytes() == str(v).encode()


def test_step_runs_once(tmp_path):
    study = Study(tmp_path, SMOKE)
    calls = []
    for _ in range(2):
        assert study.step("x", lambda: calls.append(1) or {"v": 1})["v"] == 1
    assert calls == [1] and study.work_done == 1
    assert not list((tmp_path / "steps").glob("*.tmp"))


def test_a_unit_another_process_holds_is_skipped(tmp_path):
    """Two studies on one folder (as two processes of --jobs 2): the second skips the run the first holds."""
    first, second = Study(tmp_path, SMOKE), Study(tmp_path, SMOKE)
    assert first.claim("warp-train-s0") and first.claim("warp-train-s0")
    assert second.learned("warp", 0) is None and second.held_elsewhere == ["warp-train-s0"]
    assert second.claim("warp-train-s1") and second.work_done == 0


def test_the_seed_count_waits_for_a_pilot_run_another_process_holds(smoke, tmp_path, monkeypatch):
    """A pilot run held by another process is waited for (not left out of the between-seed SD), and taken
    over once that process lets go of it."""
    import shutil
    import threading

    import examples.pretrain.study as study_mod

    monkeypatch.setattr(study_mod, "POLL_S", 0.05)
    out = tmp_path / "run"
    shutil.copytree(smoke, out, ignore=shutil.ignore_patterns(".*.lock"))
    for step in ("train", "score"):
        (out / "steps" / f"{step}-random-train-s1.json").unlink()
    other = Study(out, SMOKE)
    assert other.claim("random-train-s1")
    waiting = Study(out, SMOKE, real_clip=ROOT / "tests" / "format" / "real_clip")
    t = threading.Thread(target=waiting.run)
    t.start()
    for _ in range(600):
        if waiting.held_elsewhere.count("random-train-s1") >= 2:  # it has looked twice and is still waiting
            break
        t.join(0.1)
    assert t.is_alive() and waiting.held_elsewhere.count("random-train-s1") >= 2
    other._locks.pop("random-train-s1").close()  # the other process ends
    t.join(120.0)
    assert not t.is_alive() and (out / "steps" / "score-random-train-s1.json").is_file()
    assert waiting.work_done == 2  # it trained and scored the run itself; everything else was finished


def test_self_supervised_data_reads_no_ground_truth(smoke, tmp_path):
    """Every GT file of a training set deleted: the self-supervised loader and a training step still work,
    the labelled reader does not."""
    ds = tmp_path / "ds"
    shutil.copytree(smoke / "sets" / "train" / "rigid-cadaver", ds)
    gt = [p for p in ds.rglob("*") if p.is_file() and (p.name == "tracks.npz" or p.name.startswith(("gt_", "events_"))
                                                       or p.name == "dense.npz")]
    assert any(p.name == "tracks.npz" for p in gt)
    for p in gt:
        p.unlink()
    folders = video_folders(ds)
    frames = [read_frames_left(f) for _, f in folders]
    assert frames[0].dtype == np.uint8 and frames[0].shape[1:] == (96, 128, 3)
    net = Encoder()
    rng = np.random.default_rng(0)
    for loss in (ob.crw_loss(net, ob.crw_batch(frames, rng, 2), rng),
                 ob.supervised_loss(net, ob.warp_batch(frames, rng, 2), rng)):
        loss.backward()
        assert math.isfinite(loss.item())
    with pytest.raises(Exception, match="tracks.npz"):
        read_labelled(*folders[0])


def _points_cli(dataset: Path, checkpoint: str, out_json: Path):
    env = {**os.environ, "SYNTHSURG_POINT_CHECKPOINT": checkpoint, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "synthsurg", "points", str(dataset), "--tracker",
                           "examples.pretrain.point_tracker:PointTracker", "--json", str(out_json), "--quiet"],
                          cwd=ROOT, env=env, capture_output=True, text=True)


def test_checkpoint_scores_through_the_points_cli_as_the_study_does(smoke, tmp_path):
    """The streaming tracker of `points --tracker` gives the study's own (batched) scores of that video."""
    ckpt = smoke / "models" / "supervised-train-s0.pt"
    dataset = smoke / "sets" / "test" / "rigid-cadaver"
    r = _points_cli(dataset, str(ckpt), tmp_path / "s.json")
    assert r.returncode == 0, r.stderr
    got = json.loads((tmp_path / "s.json").read_text())
    study = json.loads((smoke / "steps" / "score-supervised-train-s0.json").read_text())["test"]
    for video, m in got["videos"].items():
        assert m["aj"] == pytest.approx(study[f"rigid-cadaver/{video}"]["aj"], abs=1e-6)


def test_a_bad_checkpoint_is_one_line_and_exit_2(smoke, tmp_path):
    dataset = smoke / "sets" / "test" / "rigid-cadaver"
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    for path in (str(tmp_path / "missing.pt"), str(bad)):
        r = _points_cli(dataset, path, tmp_path / "x.json")
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and path in lines[0]


@pytest.mark.parametrize("arm", ["random", "selfsup", "supervised"])
def test_shipped_checkpoints_load_and_are_small(arm):
    path = CHECKPOINTS / f"{arm}.pt"
    net, head, meta = load_checkpoint(path)
    assert path.stat().st_size < 400_000
    assert n_parameters(net) == n_parameters(Encoder())
    assert meta["arm"] in (("selfsup", "warp") if arm == "selfsup" else (arm,))  # the better self-supervised arm
    assert 0 < head.temperature and head.radius_cells >= 1
