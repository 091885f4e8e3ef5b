"""Array work spread over the process's cores, the same bytes as on one: fn(block) for blocks of an
axis's indices, on as many threads as OpenCV is given (the renderer's share of the machine, which the
Ray executor sets per video).

For work where each element is computed alone (elementwise numpy, 1-D FFTs along the other axis), writing
into arrays made by the caller: the values are those of one call over the whole array, whatever the number
of threads or blocks. A video's set-up (drawing and painting its textures) otherwise runs on one core while
the rest wait for the render; numpy releases the GIL in such loops. Blocks are small (BLOCK indices), so
that the temporaries of the work on them are too: each thread reuses its few, where whole-array temporaries
would hold more memory in each thread's heap.
"""

from __future__ import annotations

import functools
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Callable

import cv2 as cv

BLOCK = 64  # indices a block: a 1024 px texture's 64 rows, its temporaries 0.25 MB a plane


@functools.lru_cache(maxsize=None)  # one per thread count the process is given (Ray sets it once)
def _pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(threads, thread_name_prefix="synthsurg-blocks")


def in_blocks(fn: Callable[[slice], None], n: int, block: int = BLOCK) -> None:
    """fn(s) for the consecutive slices s of `block` indices that cover range(n), on up to
    cv.getNumThreads() threads at once (here, on one); the first exception is raised once every block has
    ended. Not from inside fn: its blocks would wait for the threads that run it."""
    blocks = [slice(a, min(a + block, n)) for a in range(0, n, block)]
    threads = cv.getNumThreads()
    if threads <= 1 or len(blocks) <= 1:
        for s in blocks:
            fn(s)
        return
    futures = [_pool(threads).submit(fn, s) for s in blocks]
    wait(futures)
    for future in futures:
        future.result()
