"""Work on independent items in processes, results in the items' order: the evaluator's and the point
scorer's `--jobs N`.

Processes are started with `spawn` (no state inherited from the parent: OpenCV's and the progress bar's
threads stay in it), so `fn` and the items must pickle: a module-level function, or functools.partial
of one. Each item's result is what a call in this process gives, so scores do not depend on N.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Sequence, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_jobs() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def process_map(fn: Callable[[T], R], items: Sequence[T], jobs: int,
                on_result: Callable[[int, R], None] | None = None) -> list[R]:
    """[fn(x) for x in items], in min(jobs, len(items)) processes (here, when that is 1); on_result(i, r)
    as each finishes. The first exception is raised once the running items end; the rest are cancelled."""
    if jobs <= 1 or len(items) <= 1:
        out = []
        for i, x in enumerate(items):
            out.append(fn(x))
            if on_result:
                on_result(i, out[-1])
        return out
    results: list = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(fn, x): i for i, x in enumerate(items)}
        try:
            for fut in as_completed(futures):
                i = futures[fut]
                results[i] = fut.result()
                if on_result:
                    on_result(i, results[i])
        except BaseException:
            pool.shutdown(cancel_futures=True)
            raise
    return results
