"""examples/pretrain: unsupervised (UDT-style) training on video alone, and the trained net as a SurgT tracker."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import require

torch = require("torch")

from examples.pretrain.data import PoolConfig, build_pool, dataset_videos  # noqa: E402
from examples.pretrain.model import DCFConfig, DCFNet, gaussian_label, subpixel_peak_px  # noqa: E402
from examples.pretrain import train as tr  # noqa: E402
from synthsurg.errors import InputError  # noqa: E402
from synthsurg.surgt.loader import iter_video  # noqa: E402
from synthsurg.surgt.toy import moving_gt, write_dataset  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
N_FRAMES = 24


def _toy(root: Path, n_videos: int = 2, shift_px: int = 1) -> Path:
    """Translating-texture stereo videos, 160x128 (no rendering)."""
    videos = {("case_1", str(i + 1)): ([moving_gt(N_FRAMES, shift_px)], [[0]]) for i in range(n_videos)}
    return write_dataset(root, videos, width_px=160, height_px=128, shift_px=shift_px)


@pytest.fixture(scope="module")
def toy_dataset(tmp_path_factory) -> Path:
    return _toy(tmp_path_factory.mktemp("pretrain") / "ds", shift_px=2)


@pytest.fixture(scope="module")
def trained(toy_dataset, tmp_path_factory):
    """A short deterministic run: (checkpoint path, held-out loss before, after, per-iteration losses)."""
    torch.set_num_threads(1)
    videos = dataset_videos(toy_dataset)
    pool = build_pool(videos, seed=0, cfg=PoolConfig(per_video=24, region_min_px=24, region_max_px=48))
    held_out = torch.from_numpy(build_pool(videos, seed=1, cfg=PoolConfig(per_video=8))).float() / 255.0
    cfg = tr.TrainConfig(iters=40, batch=8, lr=3e-3, seed=0)

    def held_out_loss(net):
        with torch.no_grad():
            return float(tr.consistency_loss(net, held_out, drop_fraction=0.0))

    torch.manual_seed(cfg.seed)
    before = held_out_loss(DCFNet(DCFConfig()).eval())  # the same init train() starts from
    net, losses = tr.train(pool, cfg, log=None)
    path = tmp_path_factory.mktemp("ckpt") / "udt.pt"
    from examples.pretrain.model import save_checkpoint

    save_checkpoint(path, net, {"test": True})
    return path, before, held_out_loss(net), losses


def test_label_and_subpixel_peak():
    g = gaussian_label(48, 2.0, torch.tensor([[3.3, -4.6], [0.0, 0.0]]))
    assert subpixel_peak_px(g).numpy() == pytest.approx(np.array([[3.3, -4.6], [0.0, 0.0]]), abs=0.05)


def test_loss_goes_down_and_is_deterministic(trained, toy_dataset):
    _, before, after, losses = trained
    assert all(math.isfinite(x) for x in losses) and math.isfinite(before) and math.isfinite(after)
    assert after < 0.9 * before, (before, after)  # on a fixed held-out batch of other crops
    assert np.mean(losses[-10:]) < np.mean(losses[:10])
    pool = build_pool(dataset_videos(toy_dataset), seed=0, cfg=PoolConfig(per_video=24, region_min_px=24,
                                                                           region_max_px=48))
    _, again = tr.train(pool, tr.TrainConfig(iters=3, batch=8, lr=3e-3, seed=0), log=None)
    assert again == losses[:3]  # same seed, same numbers


def test_training_reads_no_ground_truth(tmp_path, capsys):
    root = _toy(tmp_path / "ds", n_videos=2)
    removed = 0
    for pattern in ("gt_*", "tracks.npz", "dense.npz", "*.csv", "events_*.json"):
        for f in root.rglob(pattern):
            f.unlink()
            removed += 1
    assert removed == 2  # the toy's two gt_rectified_0.yaml
    with pytest.raises(InputError, match="gt_rectified_0.yaml"):
        next(iter_video(root / "test" / "case_1" / "1"))  # the GT really is gone
    out = tmp_path / "udt.pt"
    assert tr.main([str(root), "--out", str(out), "--iters", "3", "--batch", "4", "--per-video", "4"]) == 0
    from examples.pretrain.model import load_checkpoint

    assert load_checkpoint(out).config == DCFConfig() and "wrote" in capsys.readouterr().out


def test_bad_dataset_path_is_one_line(tmp_path, capsys):
    assert tr.main([str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.pt"), "--iters", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "file not found" in err and not (tmp_path / "x.pt").exists()


def _evaluate(dataset: Path, checkpoint: str, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "SYNTHSURG_UDT_CHECKPOINT": checkpoint}
    return subprocess.run([sys.executable, "-m", "synthsurg", "evaluate", str(dataset), "--tracker",
                           "examples.pretrain.udt_tracker:UDTTracker", "--json", str(out), "--quiet"],
                          cwd=ROOT, env=env, capture_output=True, text=True)


def test_tracker_plugs_into_the_evaluator(trained, tmp_path):
    root = _toy(tmp_path / "ds", n_videos=2, shift_px=1)
    r = _evaluate(root, str(trained[0]), tmp_path / "s.json")
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / "s.json").read_text())["test"]
    assert set(d["cases"]["case_1"]["videos"]) == {"1", "2"}
    assert d["rob_2d"] > 0.9 and d["acc_2d"] > 0.6 and d["eao"] > 0.5, d  # 1 px/frame on strong texture


def test_missing_checkpoint_is_one_line_exit_2(tiny_dataset, tmp_path):
    r = _evaluate(tiny_dataset, str(tmp_path / "none.pt"), tmp_path / "s.json")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
    assert "none.pt: file not found" in r.stderr
