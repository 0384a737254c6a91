"""The units and small rules every stage shares, each written once.

- :func:`chord_distance`: the Euclidean distance between unit vectors from their dot product,
  ``sqrt(max(2 - 2·dot, 0))`` — every patch distance in the thesis (Costello (2011), eq. 4.1) is one.
- :func:`eq56_terms`: the two terms of the novelty threshold, eq. 5.6 (``median + m · spread``).
- :data:`THESIS_GRID` and :func:`scale_to_grid`: parameters the thesis gives in cells of its 47×71
  patch grid (720×480 frames) scaled to another grid.
- :data:`FEET` and :data:`FRAMES_PER_METRE`: the thesis's tours ran at about one frame per foot.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "FEET",
    "FRAMES_PER_METRE",
    "THESIS_GRID",
    "THESIS_PATCHES",
    "chord_distance",
    "eq56_terms",
    "scale_to_grid",
]

FEET = 0.3048  # metres
FRAMES_PER_METRE = 1.0 / FEET  # the thesis's tours: about one frame per foot
THESIS_GRID = (47, 71)  # the patch grid of a 720×480 frame (15-pixel patches, hop 10)
THESIS_PATCHES = THESIS_GRID[0] * THESIS_GRID[1]  # 3337


def chord_distance(dot, dtype=None) -> np.ndarray:
    """``sqrt(max(2 - 2·dot, 0))``: the distance between unit vectors whose dot product is ``dot``
    (0 for equal vectors, √2 for vectors sharing no bin), computed in ``dot``'s precision and
    returned as ``dtype`` (default: that precision)."""
    d = np.sqrt(np.maximum(2.0 - 2.0 * np.asarray(dot), 0.0))
    return d if dtype is None else d.astype(dtype, copy=False)


def eq56_terms(grids: Sequence[np.ndarray]) -> tuple[float, float]:
    """Eq. 5.6's two terms over per-frame distance grids: the median of the frames' medians, and the
    median over frames of each frame's root-mean-square deviation about it. The threshold is
    ``median + multiplier · spread``."""
    d = [np.asarray(g, np.float64).ravel() for g in grids]
    mm = float(np.median([np.median(x) for x in d]))
    return mm, float(np.median([np.sqrt(np.mean((x - mm) ** 2)) for x in d]))


def scale_to_grid(value: float, size: int, thesis_size: int) -> int:
    """A length of ``value`` cells on the thesis's grid (``thesis_size`` rows or columns, or
    :data:`THESIS_PATCHES` for an area) on a grid of ``size``, rounded."""
    return int(round(value * size / thesis_size))
