"""--executor ray on an embedded two-worker Ray started here: the same dataset as the local executor,
worker processes recycled, a worker killed mid-video retried from scratch, a video that fails for good
reported and not retried, a driver killed mid-run resumed, an unshared --out refused before rendering.

One Ray for the module (started by the `cluster` fixture, shut down after it); with CI=true a missing Ray
fails rather than skips."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from tests.conftest import require

ray = require("ray")

from synthsurg.errors import InputError  # noqa: E402
from synthsurg.executors import VideoTask  # noqa: E402
from synthsurg.executors.lock import LOCK_NAME  # noqa: E402
from synthsurg.executors.ray_executor import PROBE_PREFIX, RayExecutor, render_task  # noqa: E402
from synthsurg.outputs import VideoOutputs  # noqa: E402
from synthsurg.format.surgt import dump_yaml  # noqa: E402
from synthsurg.pipeline import VideosFailed, generate  # noqa: E402
from synthsurg.spec import spec_to_dict  # noqa: E402
from synthsurg.verify import verify  # noqa: E402
from tests.executors.helpers import PerCase, assert_same_videos, broken, small_spec, video_folders  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
N, PER_CASE, SEED, TRACKS, FRAMES = 6, 2, 11, 16, 5
ARGS = dict(n=N, seed=SEED, per_case=PER_CASE, variant="llvm_ad_rgb", progress=False, n_tracks=TRACKS)


@pytest.fixture(scope="module")
def cluster():
    """An embedded Ray of two CPUs (two worker processes for one-CPU videos); its GCS address."""
    assert not ray.is_initialized()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR",
             object_store_memory=128 << 20)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The local executor's dataset, on all of drjit's threads (the Ray workers have one CPU each)."""
    out = tmp_path_factory.mktemp("local") / "ds"
    generate(small_spec(FRAMES), out, **ARGS)
    return out


def raylet_pid() -> int:
    """The parent of this Ray's worker processes (its raylet)."""
    return ray.get(ray.remote(num_cpus=0)(lambda: os.getppid()).remote())


def render_workers(parent: int) -> list[int]:
    """Worker processes of this Ray that are running a video now (Ray titles them ray::render_task)."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if cmdline.startswith(b"ray::render_task") and int(stat[stat.rindex(")") + 2:].split()[1]) == parent:
                pids.append(int(entry))
    return pids


def test_same_dataset_as_local_and_workers_recycled(cluster, reference, tmp_path):
    out = tmp_path / "ds"
    executor = RayExecutor(cpus_per_video=1, max_calls=1)
    generate(small_spec(FRAMES), out, **ARGS, executor=executor)
    assert verify(out) == []
    assert_same_videos(out, reference)
    assert sorted(r["label"] for r in executor.results) == [f"case_{c}/{v}" for c in (1, 2, 3) for v in (1, 2)]
    assert all(r["rendered"] for r in executor.results)
    assert len({r["pid"] for r in executor.results}) == N  # max_calls=1: a fresh worker process per video
    assert executor.owned is False and ray.is_initialized()  # the fixture's Ray is used and left running
    assert not [p for p in out.iterdir() if p.name.startswith(".synthsurg")]


@contextmanager
def killing_one_worker(out: Path):
    """SIGKILL one worker process of this Ray once a video is half written in out (while the block runs);
    yields the list that gets its pid."""
    parent, killed, stop = raylet_pid(), [], threading.Event()

    def killer():
        while not stop.is_set() and not killed:
            if list((out / "test").glob("case_*/.*.partial")):
                for pid in render_workers(parent)[:1]:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
            time.sleep(0.01)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    try:
        yield killed
    finally:
        stop.set()
        thread.join()
    assert killed, "no worker was killed"


def test_worker_killed_mid_video_is_retried_from_scratch(cluster, reference, tmp_path):
    out = tmp_path / "ds"
    executor = RayExecutor(cpus_per_video=1, max_retries=2)
    with killing_one_worker(out) as killed:
        generate(small_spec(FRAMES), out, **ARGS, executor=executor)
    assert killed[0] not in {r["pid"] for r in executor.results}  # its video was finished by another process
    assert len(executor.results) == N and verify(out) == []
    assert not list(out.rglob("*partial*"))
    assert_same_videos(out, reference)


def test_worker_killed_without_retries_fails_that_video_only(cluster, reference, tmp_path, capsys):
    out = tmp_path / "ds"
    with pytest.raises(VideosFailed) as e, killing_one_worker(out):
        generate(small_spec(FRAMES), out, **ARGS, executor=RayExecutor(cpus_per_video=1, max_retries=0))
    [(label, message)] = e.value.failures
    assert "(given up after 0 retries)" in message and "\n" not in message
    assert f"error: {label}: {message}" in capsys.readouterr().err
    assert len(video_folders(out)) == N - 1 and not (out / "manifest.json").exists()


def test_video_failing_for_good_is_reported_not_retried(cluster, tmp_path, capsys):
    good = small_spec(FRAMES)
    out = tmp_path / "ds"
    executor = RayExecutor(cpus_per_video=1)
    with pytest.raises(VideosFailed) as e:
        generate(PerCase("two", (good, broken(good), good)), out, n=3, seed=SEED, per_case=1, variant="llvm_ad_rgb",
                 progress=False, executor=executor)
    [(label, message)] = e.value.failures
    assert label == "case_2/1" and message.startswith("ArgumentError: ") and "libx264" in message
    assert f"error: case_2/1: {message}" in capsys.readouterr().err
    assert executor.remote_options["retry_exceptions"] is False and executor.remote_options["max_retries"] == 3
    assert [str(p.relative_to(out)) for p in video_folders(out)] == ["test/case_1/1", "test/case_3/1"]
    assert not (out / "manifest.json").exists() and not (out / LOCK_NAME).exists()


def test_retry_of_a_finished_video_returns_at_once(tmp_path):
    """A retried task whose first attempt finished the video (its result lost) does not render it again."""
    folder = tmp_path / "test/case_1/1"
    folder.mkdir(parents=True)
    task = VideoTask("case_1/1", "case_1_1", str(folder), small_spec(FRAMES), SEED, 0,
                     VideoOutputs(variant="llvm_ad_rgb"))
    t = time.perf_counter()
    result = render_task(task, 1)
    assert result["rendered"] is False and result["frames"] == FRAMES and time.perf_counter() - t < 0.5


def test_driver_killed_then_rerun_resumes(cluster, reference, tmp_path):
    """The driver SIGKILLed mid-run (it joined this Ray): its lock is stale, no manifest; the rerun (with an
    embedded Ray of its own) takes the lock over, keeps every finished video and renders the others."""
    preset = tmp_path / "tiny.yaml"
    preset.write_text(dump_yaml(spec_to_dict(small_spec(FRAMES))))
    out = tmp_path / "ds"
    cli = [sys.executable, "generate.py", "--out", str(out), "--preset", str(preset), "--n", str(N),
           "--videos-per-case", str(PER_CASE), "--seed", str(SEED), "--tracks", str(TRACKS), "--variant",
           "llvm_ad_rgb", "--quiet", "--executor", "ray", "--cpus-per-video", "1"]
    parent = raylet_pid()
    driver = subprocess.Popen([*cli, "--ray-address", cluster], cwd=ROOT, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not video_folders(out) and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    driver.kill()
    _, err = driver.communicate(timeout=30)
    assert driver.returncode == -signal.SIGKILL, err
    while render_workers(parent) and time.monotonic() < deadline:  # Ray stops a dead driver's tasks
        time.sleep(0.05)
    assert not render_workers(parent)
    final = video_folders(out)
    assert 1 <= len(final) < N and not (out / "manifest.json").exists() and (out / LOCK_NAME).is_file()
    kept = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for f in final for p in f.iterdir()}

    rerun = subprocess.run(cli, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert "taking over" in rerun.stderr
    assert {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in kept} == kept  # finished videos not redone
    assert verify(out) == [] and not (out / LOCK_NAME).exists() and not list(out.rglob("*partial*"))
    assert_same_videos(out, reference)


def test_unshared_out_refused_before_rendering(cluster, tmp_path, monkeypatch):
    """The workers are told another folder than the driver's --out (as on a node that does not mount it):
    one line, nothing rendered, the probes removed."""
    out, elsewhere = tmp_path / "ds", tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.setattr(RayExecutor, "worker_path", lambda self, folder: str(elsewhere))
    with pytest.raises(InputError) as e:
        generate(small_spec(FRAMES), out, **ARGS, executor=RayExecutor(cpus_per_video=1))
    message = str(e.value)
    assert f"--out {elsewhere} is not shared with the Ray workers" in message and "\n" not in message
    assert "FileNotFoundError" in message and "every node" in message
    assert not (out / "test").exists() and not (out / LOCK_NAME).exists()
    assert not list(out.glob(PROBE_PREFIX + "*")) and not list(elsewhere.iterdir())


def test_resources_of_a_video(cluster):
    executor = RayExecutor()
    executor.start("auto")
    assert (executor.cpus, executor.gpus, executor.variant) == (2, 0, "llvm_ad_rgb")  # a whole node, the CPU
    with pytest.raises(InputError, match="no node of the Ray cluster has 3 CPUs"):
        RayExecutor(cpus_per_video=3).start("auto")
    with pytest.raises(InputError, match="the Ray cluster has no GPU"):
        RayExecutor().start("cuda_ad_rgb")
    with pytest.raises(InputError, match="renders on the CPU"):
        RayExecutor(gpus_per_video=1).start("llvm_ad_rgb")
    with pytest.raises(InputError, match="--max-calls must be 0 or more"):
        RayExecutor(max_calls=-1)
