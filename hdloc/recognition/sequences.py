"""Offline sequence rules of the location model: regions visited in order (dynamic programming)
and a centred majority vote."""

from __future__ import annotations

import numpy as np

__all__ = ["left_to_right_path", "majority_filter"]


def left_to_right_path(cost: np.ndarray) -> np.ndarray:
    """The cheapest assignment of N frames to regions 0..J-1 visited in order (each region at
    least once when N >= J), by dynamic programming over ``cost`` (N, J); costs are taken
    relative to each frame's best region."""
    cost = np.asarray(cost, np.float64)
    n, j = cost.shape
    c = cost - cost.min(axis=1, keepdims=True)
    acc = np.full((n, j), np.inf)
    back = np.zeros((n, j), np.int8)
    acc[0, 0] = c[0, 0]
    for t in range(1, n):
        stay = acc[t - 1]
        move = np.concatenate([[np.inf], acc[t - 1, :-1]])
        take = move < stay
        acc[t] = np.where(take, move, stay) + c[t]
        back[t] = take
    path = np.empty(n, np.int64)
    state = j - 1 if np.isfinite(acc[-1, -1]) else int(np.argmin(acc[-1]))
    for t in range(n - 1, -1, -1):
        path[t] = state
        state -= int(back[t, state])
    return path


def majority_filter(seq: np.ndarray, width: int, n_classes: int) -> np.ndarray:
    """Centred majority vote over ``width`` frames (ties: the frame's own value)."""
    seq = np.asarray(seq, np.int64)
    if width <= 1 or seq.size == 0:
        return seq.copy()
    half = width // 2
    out = seq.copy()
    for i in range(seq.size):
        w = seq[max(0, i - half) : i + half + 1]
        c = np.bincount(w, minlength=n_classes)
        best = np.flatnonzero(c == c.max())
        out[i] = seq[i] if seq[i] in best else best[0]
    return out
