"""Labels of remembered frames as int codes (the place recogniser's ``classes_``)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..errors import InputError, InputTypeError

__all__ = ["encode_labels"]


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
