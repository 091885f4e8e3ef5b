"""--jobs N: videos scored in N processes give the same file, to the bit, as one process."""

import json

import pytest

from synthsurg.cli import main
from synthsurg.errors import InputError
from synthsurg.parallel import process_map


def square(x: int) -> int:
    if x < 0:
        raise InputError(f"item {x}: negative")
    return x * x


def test_process_map_keeps_the_order_and_raises_a_workers_error():
    seen = []
    assert process_map(square, [3, 1, 2], 2, lambda i, r: seen.append((i, r))) == [9, 1, 4]
    assert sorted(seen) == [(0, 9), (1, 1), (2, 4)]
    with pytest.raises(InputError, match="item -1: negative"):
        process_map(square, [1, -1, 2], 2)


def test_evaluate_jobs_give_identical_scores(tiny_dataset, tmp_path):
    outs = []
    for jobs in ("1", "3"):
        out = tmp_path / f"jobs{jobs}.json"
        assert main(["evaluate", str(tiny_dataset), "--tracker", "csrt", "--json", str(out), "--quiet",
                     "--jobs", jobs]) == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    assert json.loads(outs[0])["test"]["cases"]["case_2"]["videos"]["1"]["keypoints"][0]["anchors"][0]["box_left"]


def test_points_jobs_give_identical_scores(tmp_path):
    from tests.points.toy_tracks import write_toy_points

    root = write_toy_points(tmp_path / "ds", n=12, videos=(("case_1", "1"), ("case_1", "2"), ("case_2", "1")),
                            occluded={1: range(3, 6)})
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}.json"
        assert main(["points", str(root), "--tracker", "points-lk", "--json", str(out), "--quiet", "--jobs", jobs,
                     "--save-predictions", str(tmp_path / f"p{jobs}.npz")]) == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    assert (tmp_path / "p1.npz").read_bytes() == (tmp_path / "p2.npz").read_bytes()


def test_jobs_must_be_a_positive_number(tiny_dataset, capsys):
    with pytest.raises(SystemExit) as e:
        main(["evaluate", str(tiny_dataset), "--jobs", "0"])
    assert e.value.code == 2 and "--jobs must be at least 1, got 0" in capsys.readouterr().err
