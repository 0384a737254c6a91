"""Editing a location model's regions after training (Costello (2011), Ch. V §IV.B, the thesis's
future work): novel regions added, a region split where its frames change. A mixin of
:class:`~hdloc.recognition.model.LocationModel`, which it needs for its features and local models."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .._core.progress import progress as _progress
from .._core.validation import check_is_fitted
from ..errors import InputError
from ..features.extract import PatchFeatures
from ..regions.change import discover_regions
from .local_models import local_means

__all__ = ["RegionEdits"]


class RegionEdits:
    """:meth:`add_regions` and :meth:`split_region` of :class:`~hdloc.recognition.model.LocationModel`."""

    def add_regions(self, frames: Iterable[np.ndarray], progress: bool = False, return_assignment: bool = False):
        """Learn the frames of a novel region (Costello (2011), Ch. V §IV.B, the thesis's future work): cut them into
        regions with the perceptual-change curve (a single region when there are too few frames
        for its look-back), build their local models — with every percept learned so far, novel
        objects included — and add them. Returns the new regions' indices; with
        ``return_assignment`` also the new region of every frame (to label them in a
        :class:`~hdloc.memory.FrameMemory`)."""
        check_is_fitted(self)
        feats = [self.features(f) for f in _progress(frames, progress, "features")]
        if not feats:
            raise InputError("add_regions() got no frames")
        if len(feats) > max(self.config.regions.lags) + 2 * self.config.regions.min_length:
            frame_region = discover_regions(feats, self.config.regions).frame_region
        else:
            frame_region = np.zeros(len(feats), np.int32)
        new = self._add_pieces(feats, frame_region)
        return (new, frame_region.astype(np.int64) + new[0]) if return_assignment else new

    def _add_pieces(self, feats: Sequence[PatchFeatures], frame_region: np.ndarray) -> list[int]:
        """Append one region per piece (``frame_region``: 0.. per frame) with its local model."""
        n_new = int(frame_region.max()) + 1
        local, counts = local_means(feats, frame_region, n_new, self._global)
        first = self.n_regions
        self.local_means_ = np.concatenate([self.local_means_, local], axis=0)
        self.local_counts_ = np.concatenate([self.local_counts_, counts], axis=0)
        self.tours_ = np.concatenate([self.tours_, np.ones(n_new, np.int64)])
        self._refresh()
        return list(range(first, first + n_new))

    def split_region(self, region: int, frames: Iterable[np.ndarray], cuts: Sequence[int] | None = None) -> list[int]:
        """Split ``region`` when its frames (in order) cut into several regions — at ``cuts``
        (indices into ``frames`` where a new piece starts, e.g. a :class:`~hdloc.regions.SplitCandidate`'s
        borders), else where their own perceptual-change curve finds borders: the first piece
        replaces it, the others are added. Returns the indices now covering it, in frame order."""
        check_is_fitted(self)
        if not 0 <= region < self.n_regions:
            raise InputError(f"region must lie in [0, {self.n_regions}); got {region}")
        if cuts is None:
            before = self.n_regions
            added = self.add_regions(frames)
            if len(added) == 1:  # nothing to split: undo
                self._drop_regions(before)
                return [region]
        else:
            return self._split_features(region, [self.features(f) for f in frames], cuts)
        return self._replace_by_first(region, added)

    def _split_features(self, region: int, feats: Sequence[PatchFeatures], cuts: Sequence[int]) -> list[int]:
        """:meth:`split_region` at ``cuts`` of frames given as this model's features."""
        check_is_fitted(self)
        if not 0 <= region < self.n_regions:
            raise InputError(f"region must lie in [0, {self.n_regions}); got {region}")
        c = np.asarray(cuts, np.int64).ravel()
        if c.size == 0 or np.any(c <= 0) or np.any(c >= len(feats)) or np.any(np.diff(c) <= 0):
            raise InputError(f"cuts must be increasing frame indices inside (0, {len(feats)}); got {list(c)}")
        added = self._add_pieces(feats, np.searchsorted(c, np.arange(len(feats)), side="right"))
        return self._replace_by_first(region, added)

    def _replace_by_first(self, region: int, added: list[int]) -> list[int]:
        """The first added piece takes ``region``'s place; the others keep theirs (one lower)."""
        self.local_means_[region] = self.local_means_[added[0]]
        self.local_counts_[region] = self.local_counts_[added[0]]
        keep = [i for i in range(self.n_regions) if i != added[0]]
        self.local_means_ = np.ascontiguousarray(self.local_means_[keep])
        self.local_counts_ = self.local_counts_[keep]
        self.tours_ = self.tours_[keep]
        self._refresh()
        return [region] + [a - 1 for a in added[1:]]

    def _drop_regions(self, n: int) -> None:
        self.local_means_ = self.local_means_[:n]
        self.local_counts_ = self.local_counts_[:n]
        self.tours_ = self.tours_[:n]
        self._refresh()
