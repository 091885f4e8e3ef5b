"""Crash-resume, proven: `generate.py` killed with SIGKILL at chosen points (mid frame loop, inside
write_truth, after the last video folder's rename, just before the manifest), then rerun with the same
arguments. Right after each kill no folder looks complete that is not, and no manifest exists before every
video does; after the rerun the dataset passes verify and equals an uninterrupted run byte for byte.

The kills come from a driver script that wraps one function of the generator, where it is looked up, and
calls SIGKILL on itself at the Nth call; production code has no test hooks.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from synthsurg.format.surgt import read_info
from synthsurg.format.video import read_frames
from synthsurg.verify import verify

ROOT = Path(__file__).resolve().parents[1]
N_FRAMES = 6
VIDEOS = ("case_1/1", "case_1/2")
ARGS = ["--resolution", "160x128", "--frames", str(N_FRAMES), "--spp", "1", "--n", str(len(VIDEOS)),
        "--videos-per-case", "2", "--keypoints", "1", "--tracks", "16", "--dense", "--variant", "llvm_ad_rgb",
        "--quiet", "--seed", "5"]
TRUTH = ("gt_rectified_0.yaml", "gt_exact_0.csv", "events_0.json", "calibration.yaml", "info.yaml", "tracks.npz",
         "dense.npz")
VIDEO_FILES = {*TRUTH, "video.mp4"}
TOP = {"run.json", "spec.yaml", "config.yaml", "manifest.json", "test"}
DRIVER_FILES = ".synthsurg."  # OUT/.synthsurg.lock (and probes) of a running driver: a killed one leaves its lock

# Wraps one function as the generator looks it up, and SIGKILLs the process at the Nth matching call
# (before or after the real call), first writing what was hit to $CRASH_MARK so the test can tell where.
DRIVER = r'''
import json, os, signal, sys, types
from pathlib import Path

point, name, when, nth = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
seen = 0


def maybe_kill(matches, detail):
    global seen
    if matches:
        seen += 1
        if seen == nth:
            Path(os.environ["CRASH_MARK"]).write_text(json.dumps({"point": point, "detail": detail}))
            os.kill(os.getpid(), signal.SIGKILL)


def wrap(real, describe):
    def wrapped(*a, **k):
        what = describe(*a)
        if when == "before":
            maybe_kill(what is not None, what)
        out = real(*a, **k)
        if when == "after":
            maybe_kill(what is not None, what)
        return out
    return wrapped


if point == "render_frame":  # the frame loop (synthsurg.stages._frames) renders each frame through this
    import synthsurg.stages as m
    m.render_frame = wrap(m.render_frame, lambda renderer, world, f, *rest: f)
elif point == "write_truth":  # write_truth's per-keypoint files
    import synthsurg.writers as m
    m.atomic_write_text = wrap(m.atomic_write_text, lambda path, text: str(path) if Path(path).name == name else None)
elif point == "os.replace":  # os.replace as synthsurg.files sees it (atomic_folder's rename, atomic writes)
    import synthsurg.files as m
    proxy = types.ModuleType("os")
    proxy.__dict__.update(os.__dict__)
    proxy.replace = wrap(os.replace, lambda src, dst: [str(src), str(dst)] if Path(dst).name == name else None)
    m.os = proxy
else:
    raise SystemExit(f"unknown kill point {point}")

from synthsurg.cli import main
sys.exit(main(["generate", *sys.argv[5:]]))
'''


def run_generate(out: Path) -> None:
    r = subprocess.run([sys.executable, "generate.py", "--out", str(out), *ARGS], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr


def video_folder(out: Path, video: str) -> Path:
    return out / "test" / video


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run."""
    out = tmp_path_factory.mktemp("reference") / "ds"
    run_generate(out)
    assert verify(out) == []
    for video in VIDEOS:
        assert {p.name for p in video_folder(out, video).iterdir()} == VIDEO_FILES
    return out


def is_partial(p: Path) -> bool:
    return p.name.startswith(".") and "partial" in p.name


def assert_nothing_looks_complete_that_is_not(out: Path, reference: Path) -> set[str]:
    """Every final video folder holds its whole file set, its ground truth equal to the uninterrupted run's;
    manifest.json only once every video is final; anything else is a .NAME.*partial* temporary (or inside
    one). The final video folders."""
    final: set[str] = set()
    for p in sorted(out.rglob("*")):
        rel = p.relative_to(out)
        if any(is_partial(Path(part)) for part in rel.parts):
            continue  # a temporary, or inside one
        if len(rel.parts) == 1:
            assert rel.name in TOP or rel.name.startswith(DRIVER_FILES), f"{rel}: unexpected"
        elif len(rel.parts) == 2:
            assert rel.parts[0] == "test" and p.is_dir() and rel.name.startswith("case_"), f"{rel}: unexpected"
        elif len(rel.parts) == 3:
            assert p.is_dir() and f"{rel.parts[1]}/{rel.parts[2]}" in VIDEOS, f"{rel}: unexpected"
            names = {q.name for q in p.iterdir()}
            assert names == VIDEO_FILES, f"{rel}: looks final but holds {sorted(names)}"
            info = read_info(p / "info.yaml")
            assert {"calibration.yaml", info.name_video, *info.name_ground_truth} <= names, rel
            for name in TRUTH:
                assert (p / name).read_bytes() == (reference / rel / name).read_bytes(), f"{rel}/{name}"
            assert len(list(read_frames(p / "video.mp4"))) == N_FRAMES, f"{rel}: video.mp4 incomplete"
            final.add(f"{rel.parts[1]}/{rel.parts[2]}")
        else:
            assert len(rel.parts) == 4 and f"{rel.parts[1]}/{rel.parts[2]}" in final, f"{rel}: unexpected"
    if (out / "manifest.json").exists():
        assert final == set(VIDEOS), "manifest.json written before every video was complete"
    return final


def partial_folders(out: Path, video: str) -> list[Path]:
    folder = video_folder(out, video)
    return sorted(p for p in folder.parent.glob(f".{folder.name}.*partial*") if p.is_dir())


def without_dir(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip().split(":")[0] != "dir"]


def assert_equals_uninterrupted(out: Path, reference: Path) -> None:
    assert verify(out) == []
    for name in ("run.json", "spec.yaml"):
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    assert without_dir((out / "config.yaml").read_text()) == without_dir((reference / "config.yaml").read_text())
    got, want = (json.loads((d / "manifest.json").read_text()) for d in (out, reference))
    assert got["files"].keys() == want["files"].keys() and got["run"] == want["run"]
    for video in VIDEOS:
        a, b = video_folder(out, video), video_folder(reference, video)
        assert {p.name for p in a.iterdir()} == VIDEO_FILES
        for name in (*TRUTH, "video.mp4"):
            assert (a / name).read_bytes() == (b / name).read_bytes(), f"{video}/{name}"


# (kill point, the name it matches, before/after the real call, at the Nth match, what is final at the kill)
POINTS = {
    # (a) mid frame loop: before rendering frame 2 of the second video (8 frames done)
    "mid_frame_loop": ("render_frame", "", "before", N_FRAMES + 3, {"case_1/1"}),
    # (b) inside write_truth: right after the first video's first gt file, before its info.yaml
    "in_write_truth": ("write_truth", "gt_rectified_0.yaml", "after", 1, set()),
    # (c) right after the last video folder's rename, before config.yaml and manifest.json
    "after_last_rename": ("os.replace", "2", "after", 1, set(VIDEOS)),
    # (c') the manifest fully written to its temporary, config.yaml already written, not yet renamed
    "before_manifest_rename": ("os.replace", "manifest.json", "before", 1, set(VIDEOS)),
}


@pytest.mark.parametrize("where", POINTS)
def test_killed_then_rerun_equals_uninterrupted(where, reference, tmp_path):
    point, name, when, nth, final_at_kill = POINTS[where]
    out, mark = tmp_path / "ds", tmp_path / "mark.json"
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    # the driver (outside the checkout) imports this checkout's synthsurg, not an installed one
    env = {**os.environ, "CRASH_MARK": str(mark), "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, str(driver), point, name, when, str(nth), "--out", str(out), *ARGS],
                       cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == -signal.SIGKILL, f"not killed (rc {r.returncode}): {r.stderr}"
    hit = json.loads(mark.read_text())
    assert hit["point"] == point

    # right after the kill: it happened where intended, and nothing looks complete that is not
    final = assert_nothing_looks_complete_that_is_not(out, reference)
    assert final == final_at_kill
    assert not (out / "manifest.json").exists()
    if where == "mid_frame_loop":
        assert hit["detail"] == 2
        [partial] = partial_folders(out, "case_1/2")
        assert (partial / "video.mp4").is_file() and not (partial / "info.yaml").exists()
    elif where == "in_write_truth":
        [partial] = partial_folders(out, "case_1/1")
        assert Path(hit["detail"]).parent == partial
        assert (partial / "gt_rectified_0.yaml").is_file() and not (partial / "info.yaml").exists()
        assert not partial_folders(out, "case_1/2") and not (out / "test/case_1/2").exists()
    elif where == "after_last_rename":
        assert Path(hit["detail"][1]) == video_folder(out, "case_1/2") and not Path(hit["detail"][0]).exists()
        assert not (out / "config.yaml").exists()
    else:
        assert Path(hit["detail"][1]) == out / "manifest.json" and Path(hit["detail"][0]).is_file()
        assert (out / "config.yaml").is_file()
    kept = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for v in final for p in video_folder(out, v).iterdir()}
    top_temporaries = {p for p in out.iterdir() if is_partial(p)}

    # the rerun with the same arguments finishes the dataset, leaving what was complete untouched
    run_generate(out)
    assert {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in kept} == kept
    assert_nothing_looks_complete_that_is_not(out, reference)
    assert_equals_uninterrupted(out, reference)
    # the rerun removes the temporaries of the videos it redoes and of the top-level files a kill left
    # (manifest.json's, killed before its rename)
    assert not [p for p in (out / "test").rglob("*") if "partial" in p.name], "temporaries left after the rerun"
    assert not [p for p in out.iterdir() if "partial" in p.name], "top-level temporaries left after the rerun"
    assert top_temporaries or where != "before_manifest_rename"  # the case the line above is for
    assert not [p for p in out.iterdir() if p.name.startswith(DRIVER_FILES)], "the killed driver's lock is left"
