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
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .._core.errors import HdlocError, ModelFormatError, NotFittedError
from .._core.npz import load_npz, save_npz_atomic
from .._core.progress import progress
from .._core.sparse import nearest_neighbour, postings
from .._core.units import chord_distance as chord
from .._core.units import eq56_terms as _eq56
from ..config import FeatureConfig
from ..features.extract import FeatureExtractor, PatchFeatures, csr_rows
from ..percepts.learning import stack_features
from ._kernels import greedy_leaders

#: worker threads of the nearest-patch search (the numba kernel releases the GIL; patches are
#: searched independently, so the result does not depend on it). 1: search in the calling thread.
SEARCH_THREADS = min(2, os.cpu_count() or 1)
_MIN_ROWS = 64  # fewer patches a thread than this: not worth the hand-off
_pool: tuple[int, int, ThreadPoolExecutor] | None = None  # (workers, process id, pool)


def _nearest(f: PatchFeatures, post, n_b: int) -> tuple[np.ndarray, np.ndarray]:
    """``nearest_neighbour`` of every patch of ``f`` against postings ``post`` of
    ``n_b`` rows, the patches split over :data:`SEARCH_THREADS` threads by alternate grid rows
    (the floor's patches, in the popular bins, cost four times the ceiling's: halves by
    position would leave one thread waiting)."""
    global _pool
    q, t = f.n_patches, SEARCH_THREADS
    if t <= 1 or q < 2 * _MIN_ROWS:
        return nearest_neighbour(f.indptr, f.indices, f.values, *post, n_b)
    if _pool is None or _pool[:2] != (
        t - 1,
        os.getpid(),
    ):  # first use, SEARCH_THREADS changed, or a forked child (its threads are gone)
        _pool = (t - 1, os.getpid(), ThreadPoolExecutor(max_workers=t - 1, thread_name_prefix="hdloc-search"))
    rows, cols = f.grid_shape if int(np.prod(f.grid_shape)) == q else (q, 1)
    grid = np.arange(q).reshape(rows, cols)
    sels = [grid[k::t].ravel() for k in range(t)]
    part = lambda sel: nearest_neighbour(*csr_rows(f.indptr, f.indices, f.values, sel), *post, n_b)  # noqa: E731
    others = [_pool[2].submit(part, sel) for sel in sels[1:]]
    idx, dot = np.empty(q, np.int64), np.empty(q, np.float64)
    for sel, (i, d) in zip(sels, [part(sels[0])] + [x.result() for x in others]):
        idx[sel], dot[sel] = i, d
    return idx, dot


def _progress(it, on: bool, desc: str):
    return progress(it, on, desc, leave=False)  # the memories are steps of a longer build


__all__ = ["FOLDED_FEATURES", "PatchMemory", "set_search_threads"]

_FORMAT = "hdloc-patch-memory"
_VERSION = 1


def set_search_threads(n: int) -> int:
    """Threads of the exact nearest-patch search (default: 2, or 1 on a one-core machine);
    returns the previous number. Results do not depend on it."""
    global SEARCH_THREADS
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"set_search_threads: n must be an int >= 1; got {n!r}")
    prev, SEARCH_THREADS = SEARCH_THREADS, n
    return prev


#: the features a memory built by :meth:`PatchMemory.fit_frames` reads frames with, unless given:
#: low-saturation pixels folded onto one hue
FOLDED_FEATURES = FeatureConfig(achromatic_saturation=0.15)


class PatchMemory:
    """The training patches, thinned to one per ``radius`` ball, with a nearest-neighbour score.

    ``PatchMemory(radius, config).fit(features)`` remembers frames given as features;
    ``fit_frames(frames)`` extracts them with the memory's own ``config`` (default
    :data:`FOLDED_FEATURES`). ``distances(features)`` gives a frame's grid of distances to the
    nearest remembered patch; ``threshold(multiplier)`` the eq. 5.6 threshold calibrated on frames
    the memory had not seen (see :meth:`fit`). Fitted attributes end in ``_``.
    """

    def __init__(self, radius: float = 0.5, config: FeatureConfig | None = None) -> None:
        if not 0 < radius < 2:
            raise ValueError(f"radius must be in (0, 2) (unit vectors); got {radius}")
        if config is not None and not isinstance(config, FeatureConfig):
            raise TypeError(f"config must be a FeatureConfig or None; got {type(config).__name__}")
        self.radius = float(radius)
        self.config = config  # its own features (fit_frames), or None: the caller's (fit)
        self._extractor = FeatureExtractor(config) if config is not None else None
        self.indptr_: np.ndarray | None = None

    def _set(self, indptr, indices, values, n_features: int, frame_of, median=None, spread=None) -> PatchMemory:
        """The fitted state (CSR rows of the kept patches, the frame of each, eq. 5.6's terms)."""
        self.indptr_ = np.ascontiguousarray(indptr, np.int64)
        self.indices_ = np.ascontiguousarray(indices, np.int32)
        self.values_ = np.ascontiguousarray(values, np.float32)
        self.n_features_ = int(n_features)
        self.frame_of_ = np.asarray(frame_of, np.int64)
        self.median_, self.spread_ = median, spread
        if self.frame_of_.shape != (len(self),):
            raise ValueError(f"frame_of must give one frame per vector ({len(self)}); got {self.frame_of_.shape}")
        self._post = postings(self.indptr_, self.indices_, self.values_, self.n_features_)
        return self

    def _check_fitted(self) -> None:
        if self.indptr_ is None:
            raise NotFittedError("this PatchMemory is not fitted: call fit(features) or fit_frames(frames) first")

    def __len__(self) -> int:
        return 0 if self.indptr_ is None else int(self.indptr_.shape[0] - 1)

    def __repr__(self) -> str:
        if self.indptr_ is None:
            return f"PatchMemory(radius {self.radius}, not fitted)"
        cal = f", threshold {self.threshold():.3f}" if self.median_ is not None else ""
        return f"PatchMemory({len(self)} vectors, radius {self.radius}{cal})"

    # ------------------------------------------------------------------ building
    @staticmethod
    def _select(
        features: Sequence[PatchFeatures], radius: float, db=None, first_frame: int = 0, progress: str | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Leader selection over the frames in order: a patch is kept unless a kept patch (of an
        earlier frame, of the initial ``db``, or earlier in its own frame) lies within ``radius``
        of it. Returns the new CSR (the initial rows first) and the frame of each new row."""
        min_dot = 1.0 - radius * radius / 2.0  # |a - b| < r  <=>  a·b > 1 - r²/2 for unit vectors
        frame_of = [np.zeros(0, np.int64)]
        for k, f in enumerate(_progress(features, progress is not None, progress or ""), start=first_frame):
            if db is None:
                best = np.zeros(f.n_patches)
            else:
                post = postings(*db, f.n_features)
                best = _nearest(f, post, db[0].size - 1)[1]
            cand = np.flatnonzero(best < min_dot).astype(np.int64)
            keep = cand[greedy_leaders(f.indptr, f.indices, f.values, cand, min_dot)]
            ip, ix, vv = stack_features([f], [keep])
            db = (
                (ip, ix, vv)
                if db is None
                else (
                    np.concatenate([db[0], ip[1:] + db[0][-1]]),
                    np.concatenate([db[1], ix]),
                    np.concatenate([db[2], vv]),
                )
            )
            frame_of.append(np.full(keep.size, k, np.int64))
        return db[0], db[1], db[2], np.concatenate(frame_of)

    def fit(self, features: Sequence[PatchFeatures], calibrate: bool = True, progress: bool = False) -> PatchMemory:
        """Remember the patches of ``features`` (frames without novel objects, in tour order); returns self.

        With ``calibrate`` (at least 10 frames), a memory of the even frames scores the odd ones
        and eq. 5.6 over those grids gives the threshold terms — the frames a memory scores must
        not be in it, or every patch is its own nearest neighbour at distance 0.
        """
        features = list(features)
        if not features:
            raise HdlocError("PatchMemory.fit needs at least one frame")
        nf = {f.n_features for f in features}
        if len(nf) != 1:
            raise HdlocError(f"frames of different feature layouts: {sorted(nf)} bins")
        median = spread = None
        if calibrate:
            if len(features) < 10:
                raise HdlocError(
                    "calibrating a PatchMemory needs at least 10 frames (half remembered, half scored); got "
                    f"{len(features)}"
                )
            sel = self._select(features[0::2], self.radius, progress="patch memory, half" if progress else None)
            half = PatchMemory(self.radius)._set(*sel[:3], features[0].n_features, sel[3])
            median, spread = _eq56(
                [half.distances(f) for f in _progress(features[1::2], progress, "patch memory, calibration")]
            )
        ip, ix, vv, fo = self._select(features, self.radius, progress="patch memory" if progress else None)
        return self._set(ip, ix, vv, features[0].n_features, fo, median, spread)

    def fit_frames(self, frames, calibrate: bool = True, progress: bool = False) -> PatchMemory:
        """:meth:`fit` on RGB frames with the memory's own features (``config``; default
        :data:`FOLDED_FEATURES`, low-saturation pixels on one hue); returns self. Own features let the
        memory fold while the location model keeps the thesis's binning: folding halves the memory's
        false alarms from lighting (grey walls whose hue jitters at low saturation) but costs the
        model percepts (``benchmarks/bench_novelty.py --achromatic``). Score with :meth:`distances_frame`."""
        if self.config is None:
            self.config, self._extractor = FOLDED_FEATURES, FeatureExtractor(FOLDED_FEATURES)
        return self.fit([self._extractor(f) for f in _progress(frames, progress, "features")], calibrate, progress)

    def features(self, frame: np.ndarray) -> PatchFeatures:
        """A frame's features as this memory reads them (its own config, see :meth:`fit_frames`)."""
        if self._extractor is None:
            raise HdlocError(
                "this PatchMemory reads the caller's features (built with fit, no config); pass features to "
                "distances(), or build it with fit_frames"
            )
        return self._extractor(frame)

    def distances_frame(self, frame: np.ndarray) -> np.ndarray:
        """:meth:`distances` of an RGB frame, extracted with the memory's own features."""
        return self.distances(self.features(frame))

    def _check_layout(self, features: PatchFeatures) -> None:
        self._check_fitted()
        if features.n_features != self.n_features_:
            raise HdlocError(f"the frame has {features.n_features} bins per patch, the memory {self.n_features_}")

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
        ip, ix, vv, fo = self._select([features], self.radius, (self.indptr_, self.indices_, self.values_), first)
        self._set(ip, ix, vv, self.n_features_, np.concatenate([self.frame_of_, fo]), self.median_, self.spread_)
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
        n_old, old_post = len(self), self._post
        first = int(self.frame_of_.max()) + 1 if self.frame_of_.size else 0
        new, frame_of, olds = self._leaders_against(features, old_post, first)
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
            new_post = postings(*new, self.n_features_)
        out = []
        for f, (oi, od) in zip(features, olds):
            if n_new:  # the grown memory's nearest row: the old one unless a new row is strictly nearer (ties: lowest)
                ni, nd = _nearest(f, new_post, n_new)
                nearer = nd > od
                oi, od = np.where(nearer, ni + n_old, oi), np.where(nearer, nd, od)
            out.append((oi.astype(np.int64).reshape(f.grid_shape), chord(od, np.float32).reshape(f.grid_shape)))
        return out

    def _leaders_against(self, features: list[PatchFeatures], old_post, first: int):
        """Leader selection of ``features`` against the memory as it was (``old_post``) and the rows
        the batch adds as it goes: the batch's new CSR rows, their frames, and each frame's search of the old memory."""
        min_dot = 1.0 - self.radius * self.radius / 2.0
        new = (np.zeros(1, np.int64), np.zeros(0, np.int32), np.zeros(0, np.float32))
        olds, frame_of = [], []
        for k, f in enumerate(features):
            oi, od = _nearest(f, old_post, len(self))
            best = od
            if new[0].size > 1:  # the rows earlier frames of the batch added
                best = np.maximum(od, _nearest(f, postings(*new, self.n_features_), new[0].size - 1)[1])
            cand = np.flatnonzero(best < min_dot).astype(np.int64)
            keep = cand[greedy_leaders(f.indptr, f.indices, f.values, cand, min_dot)]
            ip, ix, vv = stack_features([f], [keep])
            new = (
                np.concatenate([new[0], ip[1:] + new[0][-1]]),
                np.concatenate([new[1], ix]).astype(np.int32),
                np.concatenate([new[2], vv]).astype(np.float32),
            )
            frame_of.append(np.full(keep.size, first + k, np.int64))
            olds.append((oi, od))
        return new, frame_of, olds

    # ------------------------------------------------------------------ scoring
    def distances(self, features: PatchFeatures) -> np.ndarray:
        """The grid of each patch's distance to its nearest remembered patch (float32)."""
        return self.nearest(features)[1]

    def nearest(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        """Grids of each patch's nearest remembered patch (its row, int64) and the distance to it
        (float32); a patch sharing no bin with any remembered one gets row 0 at distance √2."""
        self._check_layout(features)
        idx, dot = _nearest(features, self._post, len(self))
        return idx.reshape(features.grid_shape), chord(dot, np.float32).reshape(features.grid_shape)

    def threshold(self, multiplier: float = 3.0) -> float:
        """Eq. 5.6 on the held-out grids: ``median_ + multiplier · spread_``."""
        self._check_fitted()
        if self.median_ is None or self.spread_ is None:
            raise HdlocError("this PatchMemory is not calibrated: fit it with calibrate=True")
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
        self._check_fitted()
        arrays = dict(indptr=self.indptr_, indices=self.indices_, values=self.values_, frame_of=self.frame_of_)
        return arrays, {
            "n_features": self.n_features_,
            "radius": self.radius,
            "median": self.median_,
            "spread": self.spread_,
            "config": self.config.to_dict() if self.config is not None else None,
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
            mem = cls(meta["radius"], config)
            return mem._set(
                ip, a["indices"], a["values"], meta["n_features"], a["frame_of"], meta["median"], meta["spread"]
            )
        except ValueError as exc:
            raise ModelFormatError(f"{path}: {exc}") from exc

    @classmethod
    def load(cls, path: str | os.PathLike) -> PatchMemory:
        """Read a memory written by :meth:`save`; a bad file gets a :class:`ModelFormatError`."""
        a, meta = load_npz(path, cls._ARRAYS + ("meta_json",), "patch memory", _FORMAT, _VERSION)
        return cls._from_state(a, meta, path)
