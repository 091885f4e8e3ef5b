"""Work in blocks on the process's cores: every index once, the same bytes whatever the thread count."""

import threading

import cv2 as cv
import numpy as np
import pytest

from synthsurg.world.blocks import in_blocks
from synthsurg.world.texture import PALETTES, load_maps, periodic_noise, recolour, tissue_maps, with_vessels
from synthsurg.world.timeline import build_world
from tests.conftest import tiny_spec


@pytest.fixture
def threads():
    """Sets OpenCV's thread count for a test (the blocks' count), and puts it back after it."""
    before = cv.getNumThreads()
    yield cv.setNumThreads
    cv.setNumThreads(before)


def test_blocks_cover_each_index_once_and_run_at_once(threads):
    threads(3)
    seen = []
    together = threading.Barrier(3, timeout=10)  # broken (an error) unless three blocks run at the same time

    def record(s: slice) -> None:
        seen.append((s.start, s.stop))
        together.wait()

    in_blocks(record, 10, block=4)
    assert sorted(seen) == [(0, 4), (4, 8), (8, 10)]
    threads(1)
    seen.clear()
    here = threading.current_thread()
    in_blocks(lambda s: seen.append((s.start, s.stop, threading.current_thread())), 10, block=4)  # one by one, here
    assert seen == [(0, 4, here), (4, 8, here), (8, 10, here)]


def test_a_failing_block_raises_after_every_block_has_ended(threads):
    threads(2)
    done = []

    def work(s: slice) -> None:
        if s.start == 0:
            raise ValueError("block 0")
        threading.Event().wait(0.2)
        done.append(s.start)

    with pytest.raises(ValueError, match="block 0"):
        in_blocks(work, 4, block=2)
    assert done == [2]


def test_textures_are_the_same_bytes_on_one_thread_and_on_several(threads):
    rng = np.random.default_rng
    liver = load_maps("liver")

    def draw():
        maps = tissue_maps(rng(4), 128, PALETTES["fat"])  # lobules, patches: every layer of the maps
        world = build_world(tiny_spec(organs={"solid": 1, "bowel": 1, "fat": 1}, tissue={"texture_px": 128}), 3, 0)
        return (*(m.albedo for m in world.maps), periodic_noise(rng(2), 256, 1.6, 2), maps.albedo, maps.roughness,
                maps.bump, maps.vessels, with_vessels(liver, PALETTES["liver"].vessel, 1.4, rng(1)).albedo,
                with_vessels(liver, PALETTES["liver"].vessel, 0.6, rng(1)).albedo, recolour(liver, -9.0, 1.1).albedo)

    threads(1)
    one = draw()
    threads(3)
    several = draw()
    assert all(a.tobytes() == b.tobytes() for a, b in zip(one, several))
