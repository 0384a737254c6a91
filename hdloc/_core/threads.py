"""Worker threads for the kernels that release the GIL (numba ``nogil=True``), one pool per process.

A frame's patches are independent in the nearest-mean labelling and the nearest-patch search, so
splitting them over threads gives the same answer as one thread. FACTS.md measured numba's own
``parallel=True`` slower than serial code on these 2-core machines; a Python thread pool over a
serial kernel is what pays here.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..errors import InputError

__all__ = ["THREADS", "map_threads", "pool", "set_threads", "split_by_work"]

#: threads a kernel call may use (default: 2, or 1 on a one-core machine); results do not depend on it
THREADS = min(2, os.cpu_count() or 1)
_pool: tuple[int, int, ThreadPoolExecutor] | None = None  # (workers, process id, pool)


def set_threads(n: int) -> int:
    """The worker threads every kernel that releases the GIL may use (the nearest-mean labelling,
    the nearest-patch search; default 2, or 1 on a one-core machine); returns the previous number.
    Results do not depend on it. Public as ``hdloc.set_threads``."""
    global THREADS
    check_count(n)
    prev, THREADS = THREADS, n
    return prev


def check_count(n) -> None:
    """A number of threads: an int >= 1."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise InputError(f"threads must be an int >= 1; got {n!r}")


def pool(workers: int) -> ThreadPoolExecutor:
    """The process's pool of ``workers`` threads (made anew when the number changes or after a fork,
    whose child has lost the parent's threads)."""
    global _pool
    if _pool is None or _pool[:2] != (workers, os.getpid()):
        _pool = (workers, os.getpid(), ThreadPoolExecutor(max_workers=workers, thread_name_prefix="hdloc"))
    return _pool[2]


def map_threads(fn, items, threads: int | None = None) -> list:
    """``[fn(x) for x in items]`` over ``threads`` threads (default ``THREADS``), in order: for
    calls that spend their time in kernels releasing the GIL, each answer independent of the
    others. The calling thread takes every ``threads``-th item, :func:`pool` the others (``fn``
    must not wait on the pool itself)."""
    items = list(items)
    n = min(THREADS if threads is None else threads, len(items))
    if n <= 1:
        return [fn(x) for x in items]
    run = lambda part: [fn(x) for x in part]  # noqa: E731
    others = [pool(n - 1).submit(run, items[k::n]) for k in range(1, n)]
    parts = [run(items[0::n])] + [f.result() for f in others]
    out: list = [None] * len(items)
    for k, part in enumerate(parts):
        out[k::n] = part
    return out


def split_by_work(indptr: np.ndarray, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous row ranges of a CSR matrix holding about equal numbers of non-zeros."""
    n = indptr.shape[0] - 1
    cuts = np.searchsorted(indptr, np.linspace(0, indptr[-1], parts + 1)[1:-1]).tolist()
    edges = [0, *[min(max(int(c), 0), n) for c in cuts], n]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]
