"""Shared fixtures: a tiny hand-made SurgT dataset written with the format code."""

from __future__ import annotations

from pathlib import Path

import pytest

from synthsurg.surgt.toy import moving_gt, write_dataset


@pytest.fixture
def tiny_dataset(tmp_path: Path) -> Path:
    """Two cases, three videos, 30 frames each; one video has an occlusion, one two keypoints."""
    n = 30
    return write_dataset(tmp_path / "ds", {
        ("case_1", "1"): ([moving_gt(n)], [[0, 10]]),
        ("case_1", "2"): ([moving_gt(n, invisible=range(12, 15)), moving_gt(n, difficult=range(3, 6))],
                          [[0], [0, 20]]),
        ("case_2", "1"): ([moving_gt(n)], [[5]]),
    })
