"""Shared helpers of the benchmark scripts: timing, and the Gardens Point footage."""

from __future__ import annotations

import glob
import time
from pathlib import Path

import numpy as np

#: the real traversals beside the repository (``shared/realdata/gardens_point``)
GARDENS_POINT = Path(__file__).resolve().parents[2] / "shared" / "realdata" / "gardens_point"


def load_gardens_point(name: str, width: int) -> list[np.ndarray]:
    """The RGB frames of one Gardens Point traversal (``day_left``, ...), resized to ``width``."""
    import cv2

    out = []
    for f in sorted(glob.glob(str(GARDENS_POINT / name / "*.jpg"))):
        img = cv2.cvtColor(cv2.imread(f), cv2.COLOR_BGR2RGB)
        h = round(img.shape[0] * width / img.shape[1])
        out.append(cv2.resize(img, (width, h), interpolation=cv2.INTER_AREA))
    return out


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
