"""A memory of the patches seen in training, for novelty by nearest neighbour (beyond the thesis).

The thesis's novelty score ``D_p`` is a patch's distance to the nearest *percept mean* (Costello (2011), Ch.
V §II.D and §IV.A).
A mean of a broad cluster shares few bins with many of its own members, so on the default
world about a quarter of an unchanged frame's patches lie as far from every mean as a novel
object does (``D_p ≈ √2``), and eq. 5.6 cannot separate them. :class:`PatchMemory` keeps the
training patches themselves, thinned so that no two kept vectors are closer than ``radius``
(leader selection), and scores a patch by its distance to the nearest remembered one: what the
robot has seen before scores near 0, a novel colour near √2 (per-cell AUC on the default
world's cloudy tour with placed objects: 0.98 against 0.92 for ``D_p``;
``benchmarks/bench_novelty.py``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .._core.npz import load_npz, save_npz_atomic
from .._core.progress import progress
from .._core.renamed import Renamed
from .._core.sparse import RowIndex, row_index, stack_csr
from .._core.units import chord_distance as chord
from .._core.units import eq56_terms as _eq56
from .._core.validation import check_is_fitted
from .._core.validation import describe as describe_value
from ..config import FeatureConfig
from ..config.memory import IndexConfig
from ..errors import InputError, InputTypeError, ModelFormatError
from ..features.extract import FeatureExtractor, PatchFeatures
from ..percepts.learning import stack_features
from ._index import assign_lists, learn_centroids
from ._kernels import greedy_leaders, list_postings
from ._search import Growing, GrowingLists, search_index, search_nearest


def _progress(it, on: bool, desc: str):
    return progress(it, on, desc, leave=False)  # the memories are steps of a longer build


__all__ = ["FOLDED_FEATURES", "IndexConfig", "PatchMemory"]

_FORMAT = "hdloc-patch-memory"
_FAR_ROWS = 8  # patches an indexed memory searches exactly worth a thread of their own (each costs ~100 us)
_VERSION = 1


#: the features a memory built by :meth:`PatchMemory.fit` reads frames with, unless given:
#: low-saturation pixels folded onto one hue
FOLDED_FEATURES = FeatureConfig(achromatic_saturation=0.15)


class PatchMemory:
    """The training patches, thinned to one per ``radius`` ball, with a nearest-neighbour score.

    ``PatchMemory(radius, config).fit(frames)`` remembers RGB frames read with the memory's own
    ``config`` (default :data:`FOLDED_FEATURES`); ``fit_features(features)`` remembers frames given
    as features. ``distances(frame)`` (``distances_features(features)``) gives a frame's grid of
    distances to the nearest remembered patch; ``threshold(multiplier)`` the eq. 5.6 threshold
    calibrated on frames the memory had not seen (see :meth:`fit_features`). Fitted attributes end
    in ``_``.
    """

    _fitted_attribute = "indptr_"  # None until fit: check_is_fitted reads it
    _not_fitted_hint = "is not fitted: call fit(frames) or fit_features(features) first"

    def __init__(
        self, radius: float = 0.5, config: FeatureConfig | None = None, index: IndexConfig | None = None
    ) -> None:
        if index is not None and not isinstance(index, IndexConfig):
            raise InputTypeError(f"index must be an IndexConfig or None; got {type(index).__name__}")
        self.index = index  # None: the exact search
        self.centroids_: np.ndarray | None = None  # the index's (lists, n_features), when it has one
        self.lists_: np.ndarray | None = None
        if not 0 < radius < 2:
            raise InputError(f"radius must be in (0, 2) (unit vectors); got {radius}")
        if config is not None and not isinstance(config, FeatureConfig):
            raise InputTypeError(f"config must be a FeatureConfig or None; got {type(config).__name__}")
        self.radius = float(radius)
        self.config = config  # its own features (fit), or None: the caller's (fit_features)
        self._extractor = FeatureExtractor(config) if config is not None else None
        self.indptr_: np.ndarray | None = None

    def _set(
        self, indptr, indices, values, n_features: int, frame_of, median=None, spread=None, lists=None
    ) -> PatchMemory:
        """The fitted state (CSR rows of the kept patches, the frame of each, eq. 5.6's terms)."""
        self.indptr_ = np.ascontiguousarray(indptr, np.int64)
        self.indices_ = np.ascontiguousarray(indices, np.int32)
        self.values_ = np.ascontiguousarray(values, np.float32)
        self.n_features_ = int(n_features)
        self.frame_of_ = np.asarray(frame_of, np.int64)
        self.median_, self.spread_ = median, spread
        if self.frame_of_.shape != (len(self),):
            raise InputError(f"frame_of must give one frame per vector ({len(self)}); got {self.frame_of_.shape}")
        self._post_index = None  # the exact search's RowIndex, made when first searched (_post)
        self._ivf = None
        if self.index is not None and len(self):
            if lists is not None:
                self.lists_ = np.asarray(lists, np.int32)
            self._index_rows()
        return self

    @property
    def _post(self) -> RowIndex:
        """The exact search's :class:`RowIndex` of the rows, made on first use (an indexed memory
        searches its lists and needs it only for the local searches of :class:`FrameMemory`)."""
        if self._post_index is None:
            self._post_index = row_index(self.indptr_, self.indices_, self.values_, self.n_features_)
        return self._post_index

    def _index_rows(self) -> None:
        """The list of every row without one (rows appended since) and the grouped postings; the
        centroids are learned once, from the first rows, when ``fit`` did not learn them."""
        n = len(self)
        if self.centroids_ is None:
            self.centroids_ = learn_centroids([self._as_features()], self.index, remembered=True)
        cent_t = self._centroids_t()
        old = self.lists_.shape[0] if self.lists_ is not None and self.lists_.shape[0] <= n else 0
        lab, _ = assign_lists(self.indptr_, self.indices_, self.values_, cent_t, old, n)
        self.lists_ = np.concatenate([self.lists_[:old] if old else np.zeros(0, np.int32), lab]).astype(np.int32)
        layout = list_postings(
            self.indptr_, self.indices_, self.values_, self.lists_, cent_t.shape[1], self.n_features_
        )
        self._ivf = (cent_t, self._n_probe(), layout)

    def _n_probe(self) -> int:
        """Lists a query probes: the index's ``probe``, at most as many as there are lists."""
        return min(int(self.index.probe), self._centroids_t().shape[1])

    def _centroids_t(self) -> np.ndarray:
        """The centroids transposed, ``(n_features, lists)``, made once per set of centroids."""
        cached = getattr(self, "_cent_t", None)
        if cached is None or cached[0] is not self.centroids_:
            self._cent_t = cached = (self.centroids_, np.ascontiguousarray(self.centroids_.T))
        return cached[1]

    def _as_features(self) -> PatchFeatures:
        return PatchFeatures(self.indptr_, self.indices_, self.values_, (len(self), 1), (0, 0), self.n_features_)

    def __len__(self) -> int:
        return 0 if self.indptr_ is None else int(self.indptr_.shape[0] - 1)

    def __repr__(self) -> str:
        if self.indptr_ is None:
            return f"PatchMemory(radius {self.radius}, not fitted)"
        cal = f", threshold {self.threshold():.3f}" if self.median_ is not None else ""
        return f"PatchMemory({len(self)} vectors, radius {self.radius}{cal})"

    # ------------------------------------------------------------------ building
    def _select(
        self,
        features: Sequence[PatchFeatures],
        db=None,
        first_frame: int = 0,
        progress: str | None = None,
        db_index=None,
    ):
        """Leader selection over the frames in order: a patch is kept unless a kept patch (of an
        earlier frame, of the initial ``db``, or earlier in its own frame) lies within ``radius``
        of it — found exactly (the search stops at the first such patch), or with an index by the
        index, as its queries will be: a patch whose near leader sits in a list not probed is kept,
        and so later queries near it find it. Returns the new CSR (the initial rows first), the
        frame of each new row and, with an index, the list of every row. ``db_index``: the initial
        rows' :class:`RowIndex` (with an index: their :func:`list_postings`), when there is one."""
        min_dot = 1.0 - self.radius * self.radius / 2.0  # |a - b| < r  <=>  a·b > 1 - r²/2 for unit vectors
        n_features = features[0].n_features if features else self.n_features_
        if self.index is None:
            kept = Growing(n_features)
            if db_index is not None:
                kept.parts.append((db, db_index))
            elif db is not None:
                kept.add(*db)
        else:
            kept = GrowingLists(n_features, self._centroids_t(), self._n_probe())
            if db is not None:
                kept.add(*db, self.lists_, db_index)
        pieces = [] if db is None else [db]
        lists = [self.lists_] if self.index is not None and db is not None else [np.zeros(0, np.int32)]
        frame_of = [np.zeros(0, np.int64)]
        for k, f in enumerate(_progress(features, progress is not None, progress or ""), start=first_frame):
            found = kept.reaches(f, min_dot)
            cand = np.flatnonzero(~found).astype(np.int64)
            keep = cand[greedy_leaders(f.indptr, f.indices, f.values, cand, min_dot)]
            ip, ix, vv = stack_features([f], [keep])
            if self.index is None:
                kept.add(ip, ix, vv)
            else:
                lists.append(assign_lists(ip, ix, vv, self._centroids_t(), 0, keep.size)[0])
                kept.add(ip, ix, vv, lists[-1])
            pieces.append((ip, ix, vv))
            frame_of.append(np.full(keep.size, k, np.int64))
        return (*stack_csr(pieces), np.concatenate(frame_of), np.concatenate(lists).astype(np.int32))

    fit_frames, distances_frame = Renamed("fit", " (it takes RGB frames)"), Renamed("distances", " (of an RGB frame)")

    def fit_features(
        self, features: Sequence[PatchFeatures], calibrate: bool = True, progress: bool = False
    ) -> PatchMemory:
        """Remember the patches of ``features`` (frames without novel objects, in tour order); returns self.

        With ``calibrate`` (at least 10 frames), a memory of the even frames scores the odd ones
        and eq. 5.6 over those grids gives the threshold terms — the frames a memory scores must
        not be in it, or every patch is its own nearest neighbour at distance 0.
        """
        return self._fit(features, calibrate, progress)[0]

    def _fit(self, features, calibrate: bool, progress: bool):
        """:meth:`fit_features`, and its calibration's memory of the even frames with the odd frames'
        :meth:`nearest` grids against it (``None, None`` without calibration), for a caller that
        calibrates on the same split (:class:`~hdloc.memory.FrameMemory`)."""
        features = list(features)
        if not features:
            raise InputError("PatchMemory.fit needs at least one frame")
        if not isinstance(features[0], PatchFeatures):
            raise InputTypeError(
                f"PatchMemory.fit_features takes PatchFeatures (frames go to fit); got {describe_value(features[0])}"
            )
        nf = {f.n_features for f in features}
        if len(nf) != 1:
            raise InputError(f"frames of different feature layouts: {sorted(nf)} bins")
        if self.index is not None and self.centroids_ is None:  # the index's centroids, from the frames to remember
            self.centroids_ = learn_centroids(features, self.index)
        median = spread = half = odd = None
        if calibrate:
            if len(features) < 10:
                raise InputError(
                    "calibrating a PatchMemory needs at least 10 frames (half remembered, half scored); got "
                    f"{len(features)}"
                )
            half = PatchMemory(self.radius, index=self.index)
            half.centroids_ = self.centroids_
            sel = half._select(features[0::2], progress="patch memory, half" if progress else None)
            half._set(*sel[:3], features[0].n_features, sel[3], lists=sel[4])
            odd = [half.nearest(f) for f in _progress(features[1::2], progress, "patch memory, calibration")]
            median, spread = _eq56([d for _, d in odd])
        ip, ix, vv, fo, lists = self._select(features, progress="patch memory" if progress else None)
        return self._set(ip, ix, vv, features[0].n_features, fo, median, spread, lists=lists), half, odd

    def fit(self, frames, calibrate: bool = True, progress: bool = False) -> PatchMemory:
        """:meth:`fit_features` on RGB frames with the memory's own features (``config``; default
        :data:`FOLDED_FEATURES`, low-saturation pixels on one hue); returns self. Own features let the
        memory fold while the location model keeps the thesis's binning: folding halves the memory's
        false alarms from lighting (grey walls whose hue jitters at low saturation) but costs the
        model percepts (``benchmarks/bench_novelty.py --achromatic``). Score with :meth:`distances`."""
        return self.fit_features(self._frame_features(frames, progress), calibrate, progress)

    def _frame_features(self, frames, progress: bool) -> list[PatchFeatures]:
        """RGB frames read with the memory's own features (``config``, default :data:`FOLDED_FEATURES`)."""
        frames = list(frames)
        if frames and isinstance(frames[0], PatchFeatures):
            raise InputTypeError("PatchMemory.fit takes RGB frames; features go to fit_features")
        if self.config is None:
            self.config, self._extractor = FOLDED_FEATURES, FeatureExtractor(FOLDED_FEATURES)
        return [self._extractor(f) for f in _progress(frames, progress, "features")]

    def features(self, frame: np.ndarray) -> PatchFeatures:
        """A frame's features as this memory reads them (its own config, see :meth:`fit`)."""
        if isinstance(frame, PatchFeatures):
            raise InputTypeError("PatchMemory takes an RGB frame here; features go to the *_features methods")
        if self._extractor is None:
            raise InputError(
                "this PatchMemory reads the caller's features (built with fit_features, no config); pass features "
                "to distances_features(), or build it with fit(frames)"
            )
        return self._extractor(frame)

    def distances(self, frame: np.ndarray) -> np.ndarray:
        """:meth:`distances_features` of an RGB frame, extracted with the memory's own features."""
        return self.distances_features(self.features(frame))

    def _check_layout(self, features: PatchFeatures) -> None:
        check_is_fitted(self)
        if features.n_features != self.n_features_:
            raise InputError(f"the frame has {features.n_features} bins per patch, the memory {self.n_features_}")

    def remember(self, features: PatchFeatures, cells: np.ndarray | None = None) -> int:
        """Add a frame's patches (only ``cells``, an (n, 2) array of grid cells, when given —
        e.g. a confirmed novel object's) that no remembered patch lies within ``radius`` of, so
        they are no longer novel; the threshold is kept. Returns how many were added."""
        self._check_layout(features)
        if cells is not None:
            cells = np.asarray(cells, np.int64).reshape(-1, 2)
            features = features.subset(cells[:, 0] * features.grid_shape[1] + cells[:, 1])
        before = len(self)
        first = int(self.frame_of_.max()) + 1 if self.frame_of_.size else 0
        ip, ix, vv, fo, lists = self._select(
            [features],
            (self.indptr_, self.indices_, self.values_),
            first,
            db_index=self._post if self._ivf is None else self._ivf[2],
        )
        self._set(ip, ix, vv, self.n_features_, np.concatenate([self.frame_of_, fo]), self.median_, self.spread_, lists)
        return len(self) - before

    def remember_frames(self, features: Sequence[PatchFeatures]) -> list[tuple[np.ndarray, np.ndarray]]:
        """:meth:`remember` of whole frames, in order — the same rows as frame-by-frame calls —
        returning each frame's :meth:`nearest` grids against the grown memory (what describing
        them afterwards needs). One search of the memory a frame instead of two, and its postings
        rebuilt once instead of twice a frame: the frames are searched against the memory as it
        was, and against the few rows the batch adds (``benchmarks/bench_monitor.py``)."""
        features = list(features)
        for f in features:
            self._check_layout(f)
        if not features:
            return []
        n_old, post, ivf = len(self), self._post, self._ivf
        search = (lambda f: search_nearest(f, post)) if ivf is None else (lambda f: search_index(f, ivf, n_old))
        first = int(self.frame_of_.max()) + 1 if self.frame_of_.size else 0
        new, frame_of, olds = self._leaders_against(features, search, first)
        n_new = new[0].size - 1
        if n_new:
            self._set(
                np.concatenate([self.indptr_, new[0][1:] + self.indptr_[-1]]),
                np.concatenate([self.indices_, new[1]]),
                np.concatenate([self.values_, new[2]]),
                self.n_features_,
                np.concatenate([self.frame_of_, *frame_of]),
                self.median_,
                self.spread_,
            )
            new_post = row_index(*new, self.n_features_)
        out = []
        for f, (oi, od) in zip(features, olds):
            if n_new:  # the grown memory's nearest row: the old one unless a new row is strictly nearer (ties: lowest)
                ni, nd = search_nearest(f, new_post)
                nearer = nd > od
                oi, od = np.where(nearer, ni + n_old, oi), np.where(nearer, nd, od)
            out.append((oi.astype(np.int64).reshape(f.grid_shape), chord(od, np.float32).reshape(f.grid_shape)))
        return out

    def _leaders_against(self, features: list[PatchFeatures], search, first: int):
        """Leader selection of ``features`` against the memory as it was (``search``) and the rows
        the batch adds as it goes: the batch's new CSR rows, their frames, and each frame's search of the old memory."""
        min_dot = 1.0 - self.radius * self.radius / 2.0
        batch = Growing(self.n_features_)  # the rows earlier frames of the batch added
        pieces, olds, frame_of = [], [], []
        for k, f in enumerate(features):
            oi, od = search(f)
            cand = np.flatnonzero((od < min_dot) & ~batch.reaches(f, min_dot)).astype(np.int64)
            keep = cand[greedy_leaders(f.indptr, f.indices, f.values, cand, min_dot)]
            ip, ix, vv = stack_features([f], [keep])
            batch.add(ip, ix, vv)
            pieces.append((ip, ix, vv))
            frame_of.append(np.full(keep.size, first + k, np.int64))
            olds.append((oi, od))
        new = stack_csr(pieces)
        return new, frame_of, olds

    # ------------------------------------------------------------------ scoring
    def distances_features(self, features: PatchFeatures) -> np.ndarray:
        """The grid of each patch's distance to its nearest remembered patch (float32)."""
        return self.nearest(features)[1]

    def nearest(
        self, features: PatchFeatures, within: float | None = None, exact_above: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Grids of each patch's nearest remembered patch (its row, int64) and the distance to it
        (float32); a patch sharing no bin with any remembered one gets row 0 at distance √2.

        ``within`` (a distance): only what a threshold at that distance needs, faster — a patch at
        most ``within`` from its nearest remembered patch gets that patch and distance, as without
        it; a farther one, some remembered patch farther than ``within`` (with an index: ignored).

        ``exact_above`` (with an index; a distance): every patch the index puts farther than it is
        searched exactly up to that distance. The index's distance is never below the exact one, so
        a patch it puts within the distance is within it, and one it puts beyond gets its exact
        nearest when that lies within, else stays beyond (the index's answer, or some patch the
        exact search met, whichever is nearer): which side of a threshold at ``exact_above`` a patch
        lies is the exact search's answer, and so is the nearest patch of every patch within it
        that the index put beyond. Proving that nothing lies within costs the exact search far less
        than finding the nearest patch of a patch that has none near."""
        self._check_layout(features)
        if within is not None and not within >= 0:
            raise InputError(f"within must be a distance >= 0 or None; got {within!r}")
        if exact_above is not None and not exact_above >= 0:
            raise InputError(f"exact_above must be a distance >= 0 or None; got {exact_above!r}")
        if self._ivf is not None:
            idx, dot = search_index(features, self._ivf, len(self))
            if exact_above is not None:
                # dot < floor <=> distance > exact_above (less a margin for the float32 distance's rounding)
                floor = 1.0 - float(exact_above) ** 2 / 2.0
                far = np.flatnonzero(dot < floor + 1e-6)
                if far.size:
                    # the patches an index puts far are the costly ones: a few are worth a thread
                    sub = features.subset(far)
                    idx_far, dot_far = search_nearest(sub, self._post, max(0.0, floor - 1e-6), min_rows=_FAR_ROWS)
                    better = dot_far > dot[far]
                    idx[far[better]], dot[far[better]] = idx_far[better], dot_far[better]
        else:  # dot >= floor <=> distance <= within, less a margin for the float32 distance's rounding
            floor = 0.0 if within is None else max(0.0, 1.0 - float(within) ** 2 / 2.0 - 1e-6)
            idx, dot = search_nearest(features, self._post, floor)
        return idx.reshape(features.grid_shape), chord(dot, np.float32).reshape(features.grid_shape)

    def threshold(self, multiplier: float = 3.0) -> float:
        """Eq. 5.6 on the held-out grids: ``median_ + multiplier · spread_``."""
        check_is_fitted(self)
        if self.median_ is None or self.spread_ is None:
            raise InputError("this PatchMemory is not calibrated: fit it with calibrate=True")
        return float(self.median_ + multiplier * self.spread_)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """One ``.npz`` (no pickle), written to a temporary name and renamed."""
        arrays, meta = self._state()
        meta.update(format=_FORMAT, format_version=_VERSION)
        return save_npz_atomic(Path(path), dict(arrays, meta_json=np.frombuffer(json.dumps(meta).encode(), np.uint8)))

    _ARRAYS = ("indptr", "indices", "values", "frame_of")

    def _state(self) -> tuple[dict, dict]:
        """Its arrays and header fields, as :meth:`save` writes them (and FrameMemory, inside its file)."""
        check_is_fitted(self)
        arrays = dict(indptr=self.indptr_, indices=self.indices_, values=self.values_, frame_of=self.frame_of_)
        if self.centroids_ is not None:
            arrays.update(centroids=self.centroids_, lists=self.lists_)
        return arrays, {
            "n_features": self.n_features_,
            "radius": self.radius,
            "median": self.median_,
            "spread": self.spread_,
            "config": self.config.to_dict() if self.config is not None else None,
            "index": None if self.index is None else asdict(self.index),
        }

    @classmethod
    def _from_state(cls, a: dict, meta: dict, path) -> PatchMemory:
        """:meth:`_state` read back, checked: a bad file gets a :class:`ModelFormatError`."""
        ip = a["indptr"]
        if ip.ndim != 1 or ip.size < 1 or ip[-1] != a["indices"].size or a["indices"].size != a["values"].size:
            raise ModelFormatError(f"{path}: the patch CSR arrays do not fit together")
        if a["indices"].size and (a["indices"].min() < 0 or a["indices"].max() >= meta["n_features"]):
            raise ModelFormatError(f"{path}: bin indices outside [0, {meta['n_features']})")
        config = FeatureConfig.from_dict(meta["config"]) if meta.get("config") else None
        try:
            mem = cls(meta["radius"], config, IndexConfig(**meta["index"]) if meta.get("index") else None)
            if mem.index is not None and a.get("centroids") is not None:
                if a["centroids"].ndim != 2 or a["centroids"].shape[1] != meta["n_features"]:
                    raise InputError(f"centroids of shape {a['centroids'].shape} do not fit {meta['n_features']} bins")
                mem.centroids_ = np.ascontiguousarray(a["centroids"], np.float32)
                mem.lists_ = np.asarray(a["lists"], np.int32)
            return mem._set(
                ip, a["indices"], a["values"], meta["n_features"], a["frame_of"], meta["median"], meta["spread"]
            )
        except ValueError as exc:
            raise ModelFormatError(f"{path}: {exc}") from exc

    @classmethod
    def load(cls, path: str | os.PathLike) -> PatchMemory:
        """Read a memory written by :meth:`save`; a bad file gets a :class:`ModelFormatError`."""
        a, meta = load_npz(
            path, cls._ARRAYS + ("meta_json",), "patch memory", _FORMAT, _VERSION, optional=("centroids", "lists")
        )
        return cls._from_state(a, meta, path)
