"""Freed memory goes back to the system after each video."""

from __future__ import annotations

from pathlib import Path

import pytest

from synthsurg import executors, stages
from synthsurg.executors import VideoTask
from synthsurg.executors.memory import release_freed_memory
from synthsurg.outputs import VideoOutputs
from tests.executors.helpers import small_spec


def resident_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS in /proc/self/status")


def test_freed_blocks_under_the_heap_top_are_given_back():
    """200 MB of 64 KB blocks (each below glibc's mmap threshold, so from the heap) freed but the last, which
    pins the heap's top: glibc keeps the freed pages resident until they are trimmed."""
    blocks = [bytearray(b"x" * 65536) for _ in range(3200)]
    del blocks[:-1]
    before = resident_mb()
    assert release_freed_memory() is True  # CI's Linux: glibc
    assert before - resident_mb() > 150


def test_a_task_releases_memory_after_its_video_even_when_it_fails(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(executors, "release_freed_memory", lambda: calls.append("released"))

    def fails(*args, **kwargs):
        calls.append("rendered")
        raise RuntimeError("boom")

    monkeypatch.setattr(stages, "render_video", fails)
    task = VideoTask("case_1/1", "case_1_1", str(tmp_path / "v"), small_spec(2), 0, 0, VideoOutputs())
    with pytest.raises(RuntimeError, match="boom"):
        task.render()
    assert calls == ["rendered", "released"]
