"""The memories' settings: the inverted-file index of the nearest-patch search (beyond the thesis)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["IndexConfig"]


@dataclass(frozen=True)
class IndexConfig:
    """An inverted-file index for the nearest-patch search (beyond the thesis): the remembered
    patches are grouped around ``lists`` centroids (spherical k-means on up to ``sample`` of them,
    ``iterations`` rounds), and a query patch is compared only with the patches of the ``probe``
    lists whose centroids lie nearest it — exact within those lists, approximate overall (the
    nearest remembered patch can sit in a list not probed; ``benchmarks/bench_monitor.py`` states
    how often). ``lists=0``: ``sqrt(patches)/2`` of the frames fitted (``2·sqrt(rows)`` for a memory
    indexed after the fact), between 16 and 1024. Leader selection uses the index too."""

    lists: int = 0
    probe: int = 4
    sample: int = 20_000
    iterations: int = 10

    def __post_init__(self) -> None:
        for name in ("lists", "probe", "sample", "iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < (0 if name == "lists" else 1):
                raise InputError(f"IndexConfig.{name} must be an int >= {0 if name == 'lists' else 1}; got {v!r}")

    def n_lists(self, patches: int, remembered: bool = False) -> int:
        """Lists for centroids learned from ``patches`` frame patches (``remembered``: memory rows,
        which are leaders: fewer and more spread)."""
        if self.lists:
            return int(self.lists)
        return int(np.clip(round(2 * np.sqrt(patches) if remembered else np.sqrt(patches) / 2), 16, 1024))
