"""Run batch work on all cores with threads.

The heavy steps are numpy and open3d calls that release the GIL, so splitting a batch into one
contiguous chunk per core and running the chunks on threads uses both cores of a small machine
without copying the cloud into worker processes. Results do not depend on the number of
workers: chunks are contiguous and reassembled in order.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import numpy as np

T = TypeVar("T")

_POOLS: dict[int, ThreadPoolExecutor] = {}


def available_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def resolve_workers(workers: int) -> int:
    """0 means one worker per available CPU."""
    return available_cpus() if workers <= 0 else workers


def _die_with_parent() -> None:
    """Worker initializer: ask Linux to end this process when its parent dies. Without it, a
    dataset generation whose main process was killed left its spawn workers running their
    queued shards for minutes, unseen, on the cores the next job needed."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)


def process_pool(workers: int):
    """A spawn-context process pool whose workers end when this process does (on Linux)."""
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    return ProcessPoolExecutor(
        workers, mp_context=get_context("spawn"), initializer=_die_with_parent
    )


def map_unordered(fn: Callable[..., T], items: list, workers: int, *args) -> Iterator[T]:
    """fn(item, *args) for every item, yielded as each finishes: in this process, in order, for
    one worker; else on a process pool (``process_pool``), items submitted in their order."""
    from concurrent.futures import as_completed

    n = resolve_workers(workers)
    if n == 1:
        for item in items:
            yield fn(item, *args)
        return
    with process_pool(n) as pool:
        futures = [pool.submit(fn, item, *args) for item in items]
        for fut in as_completed(futures):
            yield fut.result()


def chunk_bounds(n: int, workers: int, min_chunk: int = 64) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) chunks covering range(n), at most ``workers`` of them."""
    parts = max(1, min(workers, n // min_chunk))
    edges = np.linspace(0, n, parts + 1).astype(int)
    return [(int(a), int(b)) for a, b in itertools.pairwise(edges)]


def map_chunks(fn: Callable[[int, int], T], n: int, workers: int, min_chunk: int = 64) -> list[T]:
    bounds = chunk_bounds(n, resolve_workers(workers), min_chunk)
    if len(bounds) == 1:
        return [fn(*bounds[0])]
    pool = _POOLS.get(len(bounds))
    if pool is None:
        pool = _POOLS[len(bounds)] = ThreadPoolExecutor(len(bounds), thread_name_prefix="graspd")
    return list(pool.map(lambda b: fn(*b), bounds))
