"""Labels of remembered frames as int codes (the place recogniser's ``classes_``), and their poses checked."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..errors import InputError, InputTypeError

__all__ = ["encode_labels", "tour_poses"]


def encode_labels(labels: Iterable, n: int, classes: list | None, first: bool) -> tuple[np.ndarray, list | None]:
    """``(codes, classes)`` for ``n`` frames' labels: ints as given (``classes`` unchanged); any other
    hashable labels (strings, ...) numbered in order of first appearance after the ``classes`` already
    known, which answers carry back. ``first``: the first tour (ints may follow any earlier fit)."""
    labels = list(labels)
    if len(labels) != n:
        raise InputError(f"labels must give one label per frame ({n}); got {len(labels)}")
    ints = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in labels)
    if ints and (first or classes is None):
        return np.asarray(labels, np.int64), classes
    if not first and classes is None:
        raise InputError("labels must be ints like the first tour's (it was fitted with int labels)")
    try:
        known = {c: k for k, c in enumerate(classes or [])}
        for v in labels:
            if v not in known:
                known[v] = len(known)
    except TypeError:
        raise InputTypeError("labels must be hashable (ints, strings, ...)") from None
    return np.array([known[v] for v in labels], np.int64), list(known)


def tour_poses(poses, n: int, have: np.ndarray | None) -> np.ndarray | None:
    """A tour's poses as (n, k) float64, checked against the memory's poses ``have`` (None: a first
    tour, or a memory without poses) — NaN rows for a tour without, once the memory has poses."""
    if poses is None:
        return None if have is None else np.full((n, have.shape[1]), np.nan)
    try:
        poses = np.asarray(poses, np.float64)
    except (TypeError, ValueError):
        raise InputTypeError("poses must be numbers, one row per frame") from None
    poses = poses.reshape(n, -1) if poses.ndim == 1 and poses.size == n else poses
    if poses.ndim != 2 or poses.shape[0] != n or poses.shape[1] < 1:
        raise InputError(f"poses must hold one row per frame ({n}); got shape {poses.shape}")
    if have is not None and have.shape[1] != poses.shape[1]:
        raise InputError(f"poses must have the remembered tours' {have.shape[1]} columns; got {poses.shape[1]}")
    return poses
