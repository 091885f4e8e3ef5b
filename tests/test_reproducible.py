"""The same seed and arguments give the same bytes, video included, whatever runs beside them, however many
threads drjit has, and whatever the process rendered before (a resumed video rendered alone)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.executors.helpers import assert_same_videos

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--n", "3", "--videos-per-case", "3", "--frames", "5", "--resolution", "160x128", "--spp", "2", "--seed", "12",
        "--preset", "beating-heart", "--tracks", "32", "--variant", "llvm_ad_rgb", "--quiet"]
# generate.py with drjit on THREADS threads (set after synthsurg has pointed drjit at its libLLVM)
ON_THREADS = ("import sys; from synthsurg.render.mitsuba_env import import_mitsuba; import_mitsuba('llvm_ad_rgb'); "
              "import drjit as dr; dr.set_thread_count(int(sys.argv[1])); from synthsurg.cli import main; "
              "sys.exit(main(['generate', *sys.argv[2:]]))")


def start(out: Path, threads: int | None = None) -> subprocess.Popen:
    code = ["generate.py"] if threads is None else ["-c", ON_THREADS, str(threads)]
    return subprocess.Popen([sys.executable, *code, "--out", str(out), *ARGS], cwd=ROOT, stderr=subprocess.PIPE,
                            text=True)


def finish(*runs: subprocess.Popen) -> None:
    for r in runs:
        _, err = r.communicate()
        assert r.returncode == 0, err


@pytest.fixture(scope="module")
def alone(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("alone") / "ds"
    finish(start(out))
    return out


def test_two_runs_at_once_give_the_bytes_of_one_alone(alone, tmp_path):
    runs = [start(tmp_path / name) for name in ("a", "b")]
    finish(*runs)
    for name in ("a", "b"):
        assert_same_videos(alone, tmp_path / name)


def test_one_drjit_thread_gives_the_bytes_of_many(alone, tmp_path):
    """One thread, where every sum has one order, and eight on this machine's cores (more than it has here)."""
    finish(start(tmp_path / "one", threads=1), start(tmp_path / "eight", threads=8))
    for name in ("one", "eight"):
        assert_same_videos(alone, tmp_path / name)


def test_a_deleted_video_rendered_again_alone_gives_its_bytes(alone, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(alone, out)
    shutil.rmtree(out / "test/case_1/2")
    finish(start(out))
    assert_same_videos(alone, out)
