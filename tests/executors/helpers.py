"""What the executor tests share: tiny specs, a plan whose second case cannot be rendered, and the
comparison of two datasets (byte for byte)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from synthsurg.spec import Plan, SceneSpec
from tests.conftest import tiny_spec

FILES = ("gt_rectified_0.yaml", "gt_exact_0.csv", "events_0.json", "calibration.yaml", "info.yaml", "tracks.npz",
         "video.mp4")


def small_spec(n_frames: int = 5) -> SceneSpec:
    return tiny_spec(video={"n_frames": n_frames})


def broken(spec: SceneSpec) -> SceneSpec:
    """A spec the encoder refuses when the video starts (an x264 preset that the spec's own checks would
    not let through): a video that fails for good, as a bug would, after its scene is built."""
    return dataclasses.replace(spec, video=dataclasses.replace(spec.video, x264_preset="nope"))


@dataclasses.dataclass(frozen=True)
class PerCase(Plan):
    """One spec per case, in order."""

    def spec_for_case(self, seed: int, case_index: int) -> SceneSpec:
        return self.choices[case_index]


def video_folders(root: Path) -> list[Path]:
    """The final video folders (not the .V.*.partial temporaries)."""
    return sorted(p for p in (root / "test").glob("case_*/*") if p.is_dir() and not p.name.startswith("."))


def assert_same_videos(a: Path, b: Path) -> None:
    fa, fb = video_folders(a), video_folders(b)
    assert [p.relative_to(a) for p in fa] == [p.relative_to(b) for p in fb]
    for x, y in zip(fa, fb):
        assert sorted(p.name for p in x.iterdir()) == sorted(p.name for p in y.iterdir())
        for name in FILES:
            assert (x / name).read_bytes() == (y / name).read_bytes(), f"{x.relative_to(a)}/{name}"
