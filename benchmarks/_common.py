"""Shared timing helper of the benchmark scripts."""

from __future__ import annotations

import time

import numpy as np


def median_ms(fn, reps: int) -> float:
    """Median wall time of ``fn()`` in ms over ``reps`` calls, after one warm-up call."""
    fn()
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1000)


def paired_ms(fns, reps: int) -> list[float]:
    """Median wall time in ms of each of ``fns`` over ``reps`` rounds, the functions called in turn
    within a round (after one warm-up call each): a slow spell of a shared machine then falls on
    all of them alike, where timing one after the other can put it on one side of a comparison."""
    for fn in fns:
        fn()
    ts = [[] for _ in fns]
    for _ in range(reps):
        for t_list, fn in zip(ts, fns):
            t = time.perf_counter()
            fn()
            t_list.append(time.perf_counter() - t)
    return [float(np.median(t) * 1000) for t in ts]
