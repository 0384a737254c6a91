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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._core.errors import HdlocError, ModelFormatError
from .._core.npz import load_npz, save_npz_atomic
from .._core.progress import progress
from .._core.sparse import nearest_neighbour, postings
from ..config import FeatureConfig
from ..features.extract import FeatureExtractor, PatchFeatures, csr_rows, patch_sums
from ..percepts.learning import stack_features
from ._kernels import dtw_alignment, greedy_leaders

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


__all__ = ["PatchMemory", "FrameMemory", "FrameMatch", "FrameTracker", "bright_cells"]

_FORMAT = "hdloc-patch-memory"
_VERSION = 1


def _eq56(grids: Sequence[np.ndarray]) -> tuple[float, float]:
    """Eq. 5.6's two terms over per-frame distance grids: (median of the medians, median of
    the per-frame spreads about it)."""
    d = [np.asarray(g, np.float64).ravel() for g in grids]
    mm = float(np.median([np.median(x) for x in d]))
    return mm, float(np.median([np.sqrt(np.mean((x - mm) ** 2)) for x in d]))


class PatchMemory:
    """The training patches, thinned to one per ``radius`` ball, with a nearest-neighbour score.

    Build it with :meth:`fit`; ``distances(features)`` gives a frame's grid of distances to the
    nearest remembered patch; ``threshold(multiplier)`` the eq. 5.6 threshold calibrated on
    frames the memory had not seen (see :meth:`fit`).
    """

    def __init__(
        self,
        indptr: np.ndarray,
        indices: np.ndarray,
        values: np.ndarray,
        n_features: int,
        radius: float,
        frame_of: np.ndarray,
        median: float | None = None,
        spread: float | None = None,
        config: FeatureConfig | None = None,
    ) -> None:
        self.indptr = np.ascontiguousarray(indptr, np.int64)
        self.indices = np.ascontiguousarray(indices, np.int32)
        self.values = np.ascontiguousarray(values, np.float32)
        self.n_features, self.radius = int(n_features), float(radius)
        self.frame_of = np.asarray(frame_of, np.int64)
        self.median, self.spread = median, spread
        self.config = config  # its own features (fit_frames), or None: the caller's
        self._extractor = FeatureExtractor(config) if config is not None else None
        if self.frame_of.shape != (len(self),):
            raise ValueError(f"frame_of must give one frame per vector ({len(self)}); got {self.frame_of.shape}")
        self._post = postings(self.indptr, self.indices, self.values, self.n_features)

    def __len__(self) -> int:
        return int(self.indptr.shape[0] - 1)

    def __repr__(self) -> str:
        cal = f", threshold {self.threshold():.3f}" if self.median is not None else ""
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

    @classmethod
    def fit(
        cls, features: Sequence[PatchFeatures], radius: float = 0.5, calibrate: bool = True, progress: bool = False
    ) -> PatchMemory:
        """Remember the patches of ``features`` (frames without novel objects, in tour order).

        With ``calibrate`` (at least 10 frames), a memory of the even frames scores the odd ones
        and eq. 5.6 over those grids gives the threshold terms — the frames a memory scores must
        not be in it, or every patch is its own nearest neighbour at distance 0.
        """
        features = list(features)
        if not features:
            raise HdlocError("PatchMemory.fit needs at least one frame")
        if not 0 < radius < 2:
            raise ValueError(f"radius must be in (0, 2) (unit vectors); got {radius}")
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
            ip, ix, vv, fo = cls._select(features[0::2], radius, progress="patch memory, half" if progress else None)
            half = cls(ip, ix, vv, features[0].n_features, radius, fo)
            median, spread = _eq56(
                [half.distances(f) for f in _progress(features[1::2], progress, "patch memory, calibration")]
            )
        ip, ix, vv, fo = cls._select(features, radius, progress="patch memory" if progress else None)
        return cls(ip, ix, vv, features[0].n_features, radius, fo, median, spread)

    @classmethod
    def fit_frames(
        cls,
        frames,
        config: FeatureConfig | None = None,
        radius: float = 0.5,
        calibrate: bool = True,
        progress: bool = False,
    ) -> PatchMemory:
        """:meth:`fit` on RGB frames with the memory's own features (``config``; default: fold
        low-saturation pixels onto one hue, ``achromatic_saturation=0.15``). Own features let the
        memory fold while the location model keeps the thesis's binning: folding halves the memory's
        false alarms from lighting (grey walls whose hue jitters at low saturation) but costs the
        model percepts (``benchmarks/bench_novelty.py --achromatic``). Score with :meth:`distances_frame`."""
        config = config if config is not None else FeatureConfig(achromatic_saturation=0.15)
        ex = FeatureExtractor(config)
        mem = cls.fit([ex(f) for f in _progress(frames, progress, "features")], radius, calibrate, progress)
        mem.config, mem._extractor = config, ex
        return mem

    def features(self, frame: np.ndarray) -> PatchFeatures:
        """A frame's features as this memory reads them (its own config, see :meth:`fit_frames`)."""
        if self._extractor is None:
            raise HdlocError(
                "this PatchMemory was built on given features (PatchMemory.fit); pass features to distances(), or "
                "build it with fit_frames"
            )
        return self._extractor(frame)

    def distances_frame(self, frame: np.ndarray) -> np.ndarray:
        """:meth:`distances` of an RGB frame, extracted with the memory's own features."""
        return self.distances(self.features(frame))

    def remember(self, features: PatchFeatures, cells: np.ndarray | None = None) -> int:
        """Add a frame's patches (only ``cells``, an (n, 2) array of grid cells, when given —
        e.g. a confirmed novel object's) that no remembered patch lies within ``radius`` of, so
        they are no longer novel; the threshold is kept. Returns how many were added."""
        if features.n_features != self.n_features:
            raise HdlocError(f"the frame has {features.n_features} bins per patch, the memory {self.n_features}")
        if cells is not None:
            cells = np.asarray(cells, np.int64).reshape(-1, 2)
            features = features.subset(cells[:, 0] * features.grid_shape[1] + cells[:, 1])
        before = len(self)
        first = int(self.frame_of.max()) + 1 if self.frame_of.size else 0
        ip, ix, vv, fo = self._select([features], self.radius, (self.indptr, self.indices, self.values), first)
        self.indptr, self.indices, self.values = ip, ix.astype(np.int32), vv.astype(np.float32)
        self.frame_of = np.concatenate([self.frame_of, fo])
        self._post = postings(self.indptr, self.indices, self.values, self.n_features)
        return len(self) - before

    def remember_frames(self, features: Sequence[PatchFeatures]) -> list[tuple[np.ndarray, np.ndarray]]:
        """:meth:`remember` of whole frames, in order — the same rows as frame-by-frame calls —
        returning each frame's :meth:`nearest` grids against the grown memory (what describing
        them afterwards needs). One search of the memory a frame instead of two, and its postings
        rebuilt once instead of twice a frame: the frames are searched against the memory as it
        was, and against the few rows the batch adds (``benchmarks/bench_monitor.py``)."""
        features = list(features)
        for f in features:
            if f.n_features != self.n_features:
                raise HdlocError(f"the frame has {f.n_features} bins per patch, the memory {self.n_features}")
        if not features:
            return []
        min_dot = 1.0 - self.radius * self.radius / 2.0
        n_old, old_post = len(self), self._post
        first = int(self.frame_of.max()) + 1 if self.frame_of.size else 0
        new = (np.zeros(1, np.int64), np.zeros(0, np.int32), np.zeros(0, np.float32))
        olds, frame_of = [], []
        for k, f in enumerate(features):
            oi, od = _nearest(f, old_post, n_old)
            best = od
            if new[0].size > 1:  # the rows earlier frames of the batch added
                nd = _nearest(f, postings(*new, self.n_features), new[0].size - 1)[1]
                best = np.maximum(od, nd)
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
        n_new = new[0].size - 1
        if n_new:
            self.indptr = np.concatenate([self.indptr, new[0][1:] + self.indptr[-1]])
            self.indices = np.concatenate([self.indices, new[1]])
            self.values = np.concatenate([self.values, new[2]])
            self.frame_of = np.concatenate([self.frame_of, *frame_of])
            self._post = postings(self.indptr, self.indices, self.values, self.n_features)
            new_post = postings(*new, self.n_features)
        out = []
        for f, (oi, od) in zip(features, olds):
            if (
                n_new
            ):  # the grown memory's nearest row: the old one unless a new row is strictly nearer (ties: lowest index)
                ni, nd = _nearest(f, new_post, n_new)
                nearer = nd > od
                oi, od = np.where(nearer, ni + n_old, oi), np.where(nearer, nd, od)
            dist = np.sqrt(np.maximum(2.0 - 2.0 * od, 0.0)).astype(np.float32)
            out.append((oi.astype(np.int64).reshape(f.grid_shape), dist.reshape(f.grid_shape)))
        return out

    # ------------------------------------------------------------------ scoring
    def distances(self, features: PatchFeatures) -> np.ndarray:
        """The grid of each patch's distance to its nearest remembered patch (float32)."""
        return self.nearest(features)[1]

    def nearest(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        """Grids of each patch's nearest remembered patch (its row, int64) and the distance to it
        (float32); a patch sharing no bin with any remembered one gets row 0 at distance √2."""
        if features.n_features != self.n_features:
            raise HdlocError(f"the frame has {features.n_features} bins per patch, the memory {self.n_features}")
        idx, dot = _nearest(features, self._post, len(self))
        dist = np.sqrt(np.maximum(2.0 - 2.0 * dot, 0.0)).astype(np.float32)
        return idx.reshape(features.grid_shape), dist.reshape(features.grid_shape)

    def threshold(self, multiplier: float = 3.0) -> float:
        """Eq. 5.6 on the held-out grids: ``median + multiplier · spread``."""
        if self.median is None or self.spread is None:
            raise HdlocError("this PatchMemory is not calibrated: build it with PatchMemory.fit(..., calibrate=True)")
        return float(self.median + multiplier * self.spread)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """One ``.npz`` (no pickle), written to a temporary name and renamed."""
        arrays, meta = self._state()
        meta.update(format=_FORMAT, format_version=_VERSION)
        return save_npz_atomic(Path(path), dict(arrays, meta_json=np.frombuffer(json.dumps(meta).encode(), np.uint8)))

    _ARRAYS = ("indptr", "indices", "values", "frame_of")

    def _state(self) -> tuple[dict, dict]:
        """Its arrays and header fields, as :meth:`save` writes them (and FrameMemory, inside its file)."""
        arrays = dict(indptr=self.indptr, indices=self.indices, values=self.values, frame_of=self.frame_of)
        return arrays, {
            "n_features": self.n_features,
            "radius": self.radius,
            "median": self.median,
            "spread": self.spread,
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
        return cls(
            ip,
            a["indices"],
            a["values"],
            meta["n_features"],
            meta["radius"],
            a["frame_of"],
            meta["median"],
            meta["spread"],
            config,
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> PatchMemory:
        """Read a memory written by :meth:`save`; a bad file gets a :class:`ModelFormatError`."""
        a, meta = load_npz(path, cls._ARRAYS + ("meta_json",), "patch memory", _FORMAT, _VERSION)
        return cls._from_state(a, meta, path)


_FRAME_FORMAT = "hdloc-frame-memory"
_FRAME_VERSION = 1


@dataclass(frozen=True)
class FrameMatch:
    """The remembered frame nearest to a query frame."""

    distance: float  # L1 between the two word histograms, in [0, 2]
    frame: int  # its row in the memory
    label: int  # its label (e.g. its region), -1 when it has none


class FrameMemory:
    """Every training frame as a bag of remembered patches, for novel places (beyond the thesis).

    A frame's descriptor is the histogram of its patches' nearest :class:`PatchMemory` rows (the
    memory's leaders are the words), with one more bin for the patches farther than the patch
    memory's novelty threshold from every word; it sums to 1. A query frame's score is the L1
    distance to the nearest remembered frame: 0 for a view seen before, 2 for one sharing no
    word. The thesis's region novelty, ``min_j A_j`` (Costello (2011), Ch. V §IV.B), compares a frame with a region's
    *average* percepts, and a region's frames vary more among themselves than an untrained
    hallway differs from them (``benchmarks/bench_novelty.py``); the nearest frame keeps every view.

    Labels (one int per frame, e.g. its region) let :meth:`match` say which region the nearest
    frame belongs to; :meth:`remember` adds frames (a learned novel region's) with theirs.

    Build it with :meth:`fit`. Calibration (eq. 5.6 in the thesis's later form, ``median + 2·std``)
    scores the odd training frames against a memory of the even ones built on patches of the
    even ones only, leaving out the frames within ``exclude`` of each — a later tour never passes
    that close to a training pose, and a memory scoring its own patches would be too sure.
    """

    def __init__(
        self,
        patches: PatchMemory,
        descriptors: np.ndarray,
        labels: np.ndarray,
        novel_distance: float,
        median: float | None = None,
        spread: float | None = None,
        bright: np.ndarray | None = None,
    ) -> None:
        self.patches = patches
        self.bright = (
            None if bright is None else np.asarray(bright, bool)
        )  # (frames, rows, cols): where the lights were (fit_frames)
        if self.bright is not None and (self.bright.ndim != 3 or self.bright.shape[0] != np.shape(descriptors)[0]):
            raise ValueError(
                f"bright must be (frames, rows, cols) with one grid per frame ({np.shape(descriptors)[0]}); got "
                f"{self.bright.shape}"
            )
        d = np.ascontiguousarray(descriptors, np.float32)
        if d.ndim != 2 or d.shape[1] > len(patches) + 1:
            raise ValueError(f"descriptors must be (frames, <= {len(patches) + 1}); got {d.shape}")
        self._d = d
        self.labels = np.asarray(labels, np.int64).ravel()
        if self.labels.shape != (d.shape[0],):
            raise ValueError(f"labels must give one label per frame ({d.shape[0]}); got {self.labels.shape}")
        self.novel_distance = float(novel_distance)
        self.median, self.spread = median, spread

    def __len__(self) -> int:
        return int(self._d.shape[0])

    def __repr__(self) -> str:
        cal = f", threshold {self.threshold():.3f}" if self.median is not None else ""
        return f"FrameMemory({len(self)} frames, {len(self.patches)} words{cal})"

    # ------------------------------------------------------------------ building
    @staticmethod
    def _describe(
        patches: PatchMemory, features: PatchFeatures | None, novel_distance: float, nearest=None
    ) -> np.ndarray:
        idx, dist = patches.nearest(features) if nearest is None else nearest
        novel = dist.ravel() > novel_distance
        h = np.bincount(idx.ravel()[~novel] + 1, minlength=len(patches) + 1).astype(np.float32)
        h[0] = novel.sum()  # column 0: the novel patches; words are columns 1.. (the memory may grow)
        return h / max(float(h.sum()), 1.0)

    @classmethod
    def fit(
        cls,
        patches: PatchMemory,
        features: Sequence[PatchFeatures],
        labels: Sequence[int] | None = None,
        exclude: int = 10,
        calibrate: bool = True,
        patch_multiplier: float = 3.0,
        progress: bool = False,
    ) -> FrameMemory:
        """Remember ``features`` (the training frames, in tour order, as ``patches`` reads them —
        the frames ``patches`` was built on). ``labels``: one int per frame (default -1).
        Patches farther than ``patches.threshold(patch_multiplier)`` from every word count as novel."""
        features = list(features)
        if not features:
            raise HdlocError("FrameMemory.fit needs at least one frame")
        if labels is None:
            labels = np.full(len(features), -1, np.int64)
        labels = np.asarray(labels, np.int64).ravel()
        if labels.shape != (len(features),):
            raise ValueError(f"labels must give one label per frame ({len(features)}); got shape {labels.shape}")
        if exclude < 0:
            raise ValueError(f"exclude must be >= 0; got {exclude}")
        novel = patches.threshold(patch_multiplier)
        median = spread = None
        if calibrate:
            evens = features[0::2]
            if len(features) < 2 * exclude + 10:
                raise HdlocError(
                    f"calibrating a FrameMemory needs at least {2 * exclude + 10} frames (2 · exclude + 10); got "
                    f"{len(features)}"
                )
            half = PatchMemory.fit(evens, patches.radius, calibrate=False, progress=progress)
            ref = np.array([cls._describe(half, f, novel) for f in _progress(evens, progress, "frame memory, half")])
            scores = []
            for k, f in enumerate(_progress(features[1::2], progress, "frame memory, calibration")):
                i = 2 * k + 1
                d = _l1_to_rows(ref, cls._describe(half, f, novel))
                far = np.abs(np.arange(0, len(features), 2) - i) > exclude
                if far.any():
                    scores.append(float(d[far].min()))
            scores = np.array(scores)
            median, spread = float(np.median(scores)), float(scores.std())
        desc = np.array([cls._describe(patches, f, novel) for f in _progress(features, progress, "frame memory")])
        return cls(patches, desc, labels, novel, median, spread)

    @classmethod
    def fit_frames(
        cls,
        frames,
        config: FeatureConfig | None = None,
        labels: Sequence[int] | None = None,
        radius: float = 0.5,
        exclude: int = 10,
        calibrate: bool = True,
        progress: bool = False,
    ) -> FrameMemory:
        """:meth:`PatchMemory.fit_frames` (its own features, ``config``) and :meth:`fit` on RGB
        frames; it also keeps each frame's :func:`bright_cells` (``self.bright``)."""
        frames = list(frames)
        patches = PatchMemory.fit_frames(frames, config, radius, progress=progress)
        fm = cls.fit(patches, [patches.features(f) for f in frames], labels, exclude, calibrate, progress=progress)
        fm.bright = np.array([bright_cells(f, patches.config) for f in frames])  # for NovelObjectDetector(lighting=)
        return fm

    # ------------------------------------------------------------------ queries
    def describe(
        self, features: PatchFeatures | None, nearest: tuple[np.ndarray, np.ndarray] | None = None
    ) -> np.ndarray:
        """A frame's word histogram (column 0: its novel patches). ``nearest``: the frame's
        ``patches.nearest(features)`` when already computed (its distance grid is the patch
        novelty score too), so the search — most of the cost — runs once per frame."""
        return self._describe(self.patches, features, self.novel_distance, nearest)

    def match(
        self, features: PatchFeatures | None, around: int | None = None, window: int = 10, nearest=None
    ) -> FrameMatch:
        """The remembered frame nearest to a frame's features (as the patch memory reads them);
        with ``around``, among the remembered frames within ``window`` of it only; ``nearest`` as
        in :meth:`describe`."""
        return self._match(self.describe(features, nearest), around, window)

    def _match(self, x: np.ndarray, around: int | None = None, window: int = 10) -> FrameMatch:
        lo, hi = (
            (0, len(self))
            if around is None
            else (max(0, int(around) - window), min(len(self), int(around) + window + 1))
        )
        if lo >= hi:
            raise ValueError(f"around={around} lies outside the memory's {len(self)} frames")
        d = _l1_to_rows(self._d[lo:hi], x)
        i = int(np.argmin(d))
        return FrameMatch(float(d[i]), lo + i, int(self.labels[lo + i]))

    def align(self, features: Sequence[PatchFeatures], frames: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Line up a tour that drives the route of the remembered frames ``[0, frames)`` (default
        all) from its start to its end: dynamic time warping over the L1 distances of every tour
        frame (``features``, as the patch memory reads them) to every remembered frame. Returns,
        per tour frame, the remembered frame it lines up with and its distance to it. Where the
        tour leaves the route the path stalls on one remembered frame and the distances climb;
        a lighting change shifts all distances alike and leaves the path where it was (across
        days of the bench's world: within 1 frame on average)."""
        features = list(features)
        n = len(self) if frames is None else int(frames)
        if not features:
            raise HdlocError("align() got an empty tour")
        if not 1 <= n <= len(self):
            raise ValueError(f"frames must lie in [1, {len(self)}]; got {frames}")
        rows = self._d[:n]
        dist = np.array([_l1_to_rows(rows, self.describe(f)) for f in features], np.float64)
        path = dtw_alignment(dist)
        return path, dist[np.arange(len(features)), path]

    def match_frame(self, frame: np.ndarray) -> FrameMatch:
        """:meth:`match` of an RGB frame, through the patch memory's own features."""
        return self.match(self.patches.features(frame))

    def local_distances(self, features: PatchFeatures, frame: int, span: int = 20) -> np.ndarray:
        """Each patch's distance to the nearest word used by the remembered frames within
        ``span`` of ``frame`` (e.g. ``match(features).frame``): "seen *here* before", where
        :meth:`PatchMemory.distances` says "seen anywhere". Patches sharing no bin: √2."""
        if not 0 <= frame < len(self):
            raise ValueError(f"frame must lie in [0, {len(self)}); got {frame}")
        lo, hi = max(0, frame - span), min(len(self), frame + span + 1)
        words = np.flatnonzero(self._d[lo:hi, 1:].sum(0) > 0)
        p = self.patches
        if words.size == 0:
            return np.full(features.grid_shape, np.sqrt(2.0), np.float32)
        post = postings(*csr_rows(p.indptr, p.indices, p.values, words), p.n_features)
        dot = _nearest(features, post, words.size)[1]
        return np.sqrt(np.maximum(2.0 - 2.0 * dot, 0.0)).astype(np.float32).reshape(features.grid_shape)

    def threshold(self, multiplier: float = 2.0) -> float:
        """``median + multiplier · std`` of the held-out calibration scores (see the class)."""
        if self.median is None or self.spread is None:
            raise HdlocError("this FrameMemory is not calibrated: build it with FrameMemory.fit(..., calibrate=True)")
        return float(self.median + multiplier * self.spread)

    def remember(
        self,
        features: Sequence[PatchFeatures],
        labels: Sequence[int] | int = -1,
        patches: bool = True,
        bright: np.ndarray | None = None,
    ) -> int:
        """Add frames (e.g. a learned novel region's) with their labels; with ``patches`` their
        novel patches join the patch memory first, so they become words. ``bright``: the frames'
        :func:`bright_cells` grids, when this memory keeps them (else they count as unlit). Returns the new size."""
        features = list(features)
        lab = (
            np.broadcast_to(np.asarray(labels, np.int64), (len(features),))
            if np.ndim(labels) == 0
            else np.asarray(labels, np.int64).ravel()
        )
        if lab.shape != (len(features),):
            raise ValueError(f"labels must give one label per frame ({len(features)}); got shape {lab.shape}")
        if self.bright is not None:  # checked before anything changes
            add = (
                np.zeros((len(features), *self.bright.shape[1:]), bool) if bright is None else np.asarray(bright, bool)
            )
            if add.shape != (len(features), *self.bright.shape[1:]):
                raise ValueError(f"bright must hold one {self.bright.shape[1:]} grid per frame; got shape {add.shape}")
        nearest = self.patches.remember_frames(features) if patches else [None] * len(features)
        new = np.array([self.describe(f, nn) for f, nn in zip(features, nearest)], np.float32).reshape(
            len(features), -1
        )
        width = max(self._d.shape[1], new.shape[1] if len(features) else 0)
        pad = lambda a: np.pad(a, ((0, 0), (0, width - a.shape[1])))  # noqa: E731 — words added since
        self._d = np.ascontiguousarray(np.vstack([pad(self._d), pad(new)]) if len(features) else self._d)
        self.labels = np.concatenate([self.labels, lab])
        if self.bright is not None:
            self.bright = np.concatenate([self.bright, add])
        return len(self)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """One ``.npz`` (no pickle) with the patch memory inside, written to a temporary name and renamed."""
        patch_arrays, patch_meta = self.patches._state()
        meta = {
            "format": _FRAME_FORMAT,
            "format_version": _FRAME_VERSION,
            "novel_distance": self.novel_distance,
            "median": self.median,
            "spread": self.spread,
            "patches": patch_meta,
        }
        rows, cols = np.nonzero(self._d)
        extra = {} if self.bright is None else {"bright": self.bright}
        return save_npz_atomic(
            Path(path),
            dict(
                **extra,
                **patch_arrays,
                d_rows=rows.astype(np.int64),
                d_cols=cols.astype(np.int64),
                d_vals=self._d[rows, cols],
                d_shape=np.array(self._d.shape, np.int64),
                labels=self.labels,
                meta_json=np.frombuffer(json.dumps(meta).encode(), np.uint8),
            ),
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> FrameMemory:
        """Read a memory written by :meth:`save`; a bad file gets a :class:`ModelFormatError`."""
        a, meta = load_npz(
            path,
            ("d_rows", "d_cols", "d_vals", "d_shape", "labels", "meta_json") + PatchMemory._ARRAYS,
            "frame memory",
            _FRAME_FORMAT,
            _FRAME_VERSION,
            optional=("bright",),
        )
        patches = PatchMemory._from_state(a, meta["patches"], path)
        shape = tuple(int(v) for v in a["d_shape"])
        if (
            len(shape) != 2
            or shape[1] > len(patches) + 1
            or a["labels"].shape != (shape[0],)
            or not (a["d_rows"].size == a["d_cols"].size == a["d_vals"].size)
        ):
            raise ModelFormatError(f"{path}: the frame descriptors do not fit the patch memory or the labels")
        if a["d_rows"].size and (
            a["d_rows"].max() >= shape[0]
            or a["d_cols"].max() >= shape[1]
            or min(a["d_rows"].min(), a["d_cols"].min()) < 0
        ):
            raise ModelFormatError(f"{path}: descriptor entries outside their shape {shape}")
        d = np.zeros(shape, np.float32)
        d[a["d_rows"], a["d_cols"]] = a["d_vals"]
        try:
            return cls(patches, d, a["labels"], meta["novel_distance"], meta["median"], meta["spread"], a.get("bright"))
        except ValueError as exc:
            raise ModelFormatError(f"{path}: {exc}") from exc


class FrameTracker:
    """Follows the robot through a :class:`FrameMemory` (SeqSLAM-like): each step matches the
    last ``length`` frames as one stretch driven at the remembered tour's pace — the remembered
    frame ``j`` minimising ``Σ_k d(t−k, j−k)`` over the L1 distances ``d`` of frame ``t−k`` to
    remembered frame ``j−k`` — instead of the current frame alone. Frames along one hallway look
    alike and a change of light can make another place look nearer; a stretch of frames is
    less ambiguous (``benchmarks/bench_novelty.py`` prints how often each lands within 2 m of
    the true pose). Assumes the tours share a frame rate; ``length=1`` is ``FrameMemory.match``.
    The returned :class:`FrameMatch` carries the current frame's own distance to that frame."""

    def __init__(self, memory: FrameMemory, length: int = 10) -> None:
        if length < 1:
            raise ValueError(f"length must be >= 1; got {length}")
        self.memory, self.length = memory, int(length)
        self.reset()

    def reset(self) -> None:
        self._recent: list[np.ndarray] = []  # the last frames' distances to every remembered frame
        self.last: FrameMatch | None = None
        self.distances: np.ndarray | None = None

    def step(self, features: PatchFeatures | None, nearest: tuple[np.ndarray, np.ndarray] | None = None) -> FrameMatch:
        """The next frame (``nearest`` as in :meth:`FrameMemory.describe`)."""
        n = len(self.memory)
        d = _l1_to_rows(self.memory._d, self.memory.describe(features, nearest))
        self._recent = [
            np.pad(r, (0, n - r.size), constant_values=np.inf) if r.size < n else r for r in self._recent
        ]  # frames remembered since
        self._recent = (self._recent + [d])[-self.length :]
        total = np.zeros(n)
        for k, r in enumerate(reversed(self._recent)):  # k frames ago: remembered frame j − k
            total[k:] += r[: n - k] if k else r
            total[:k] = np.inf
        j = int(np.argmin(total))
        self.distances = d  # this frame's L1 to every remembered frame (its own nearest: argmin)
        self.last = FrameMatch(float(d[j]), j, int(self.memory.labels[j]))
        return self.last

    def nearest(self) -> FrameMatch:
        """The last frame's own nearest remembered frame — :meth:`FrameMemory.match` of it,
        from the distances the step computed."""
        if self.last is None:
            raise HdlocError("FrameTracker.nearest() before any step()")
        j = int(np.argmin(self.distances))
        return FrameMatch(float(self.distances[j]), j, int(self.memory.labels[j]))


def bright_cells(
    frame: np.ndarray, config: FeatureConfig, min_value: float = 0.95, min_fraction: float = 0.5
) -> np.ndarray:
    """The patch cells of an RGB frame at least ``min_fraction`` of whose pixels have HSV value
    ``>= min_value`` — lamps, skylights and windows, where the light is (bool grid)."""
    import cv2

    v = (cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2HSV_FULL)[..., 2] >= min_value * 255).astype(np.uint8)
    return patch_sums(v, config, config.grid_shape(*frame.shape[:2])) >= min_fraction * config.patch_size**2


def _l1_to_rows(rows: np.ndarray, x: np.ndarray) -> np.ndarray:
    """L1 distance from ``x`` to every row, both summing to 1: ``2 − 2 Σ min`` over ``x``'s bins."""
    nz = np.flatnonzero(x[: rows.shape[1]])  # bins of words newer than every row share nothing
    return np.maximum(2.0 - 2.0 * np.minimum(rows[:, nz], x[nz]).sum(1), 0.0)
