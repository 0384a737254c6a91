"""A memory of the training frames as bags of remembered patches, for novel places and for
following the robot along a remembered tour (beyond the thesis)."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._core.npz import load_npz, save_npz_atomic
from .._core.progress import progress as show_progress
from .._core.renamed import Renamed
from .._core.sparse import RowIndex, row_norms2
from .._core.units import chord_distance
from .._core.validation import check_is_fitted
from .._core.validation import describe as describe_value
from ..config import FeatureConfig
from ..errors import InputError, InputTypeError, ModelFormatError, NotFittedError
from ..features.extract import PatchFeatures, csr_rows, patch_sums
from ._kernels import dtw_alignment, kept_postings
from ._rows import Rows
from ._search import search_nearest
from .patches import IndexConfig, PatchMemory

__all__ = ["FrameMatch", "FrameMemory", "FrameTracker", "bright_cells"]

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
    word. The thesis's region novelty, ``min_j A_j`` (Costello (2011), Ch. V §IV.B), compares a frame with a
    region's *average* percepts, and a region's frames vary more among themselves than an untrained
    hallway differs from them (``benchmarks/bench_novelty.py``); the nearest frame keeps every view.

    Labels (one int per frame, e.g. its region) let :meth:`match` say which region the nearest
    frame belongs to; :meth:`remember` adds frames (a learned novel region's) with theirs.

    ``FrameMemory(config=..., radius=...).fit(frames, labels)`` remembers RGB frames, building the
    patch memory too; ``FrameMemory(patches).fit_features(features, labels)`` remembers frames read
    by a fitted patch memory. ``match(frame)`` (``match_features(features)``) finds the nearest.
    Calibration (eq. 5.6 in the thesis's later form, ``median + 2·std``) scores the odd training
    frames against a memory of the even ones built on patches of the even ones only, leaving out
    the frames within ``exclude`` of each — a later tour never passes that close to a training
    pose, and a memory scoring its own patches would be too sure. Patches farther than
    ``patches.threshold(patch_multiplier)`` from every word count as novel. Fitted attributes end in ``_``.
    """

    _fitted_attribute = "_rows"  # None until fit: check_is_fitted reads it
    _not_fitted_hint = "is not fitted: call fit(frames) or fit_features(features) first"

    def __init__(
        self,
        patches: PatchMemory | None = None,
        *,
        config: FeatureConfig | None = None,
        radius: float = 0.5,
        exclude: int = 10,
        calibrate: bool = True,
        patch_multiplier: float = 3.0,
        index: IndexConfig | None = None,
    ) -> None:
        if patches is not None and not isinstance(patches, PatchMemory):
            raise InputTypeError(f"patches must be a PatchMemory or None; got {type(patches).__name__}")
        if exclude < 0:
            raise InputError(f"exclude must be >= 0; got {exclude}")
        self.patches = patches
        self.config, self.radius, self.index = config, float(radius), index  # for fit(frames)'s patch memory
        self.exclude, self.calibrate, self.patch_multiplier = int(exclude), bool(calibrate), float(patch_multiplier)
        self._rows: Rows | None = None  # the frames' descriptors (see descriptors_)
        self.bright_: np.ndarray | None = None  # (frames, rows, cols): where the lights were (fit)

    def _set(self, rows: Rows, labels, novel_distance: float, median=None, spread=None, bright=None) -> FrameMemory:
        if rows.width > len(self.patches) + 1:
            raise InputError(f"descriptors must have <= {len(self.patches) + 1} columns; got {rows.width}")
        n = len(rows)
        labels = np.asarray(labels, np.int64).ravel()
        if labels.shape != (n,):
            raise InputError(f"labels must give one label per frame ({n}); got {labels.shape}")
        bright = None if bright is None else np.asarray(bright, bool)
        if bright is not None and (bright.ndim != 3 or bright.shape[0] != n):
            raise InputError(f"bright must be (frames, rows, cols) with one grid per frame ({n}); got {bright.shape}")
        self._rows, self.labels_, self.bright_ = rows, labels, bright
        self.novel_distance_, self.median_, self.spread_ = float(novel_distance), median, spread
        return self

    @property
    def descriptors_(self) -> np.ndarray | None:
        """The frames' word histograms, ``(frames, words + 1)`` float32 (column 0: the novel
        patches; a frame's columns beyond the words it knew are 0) — a dense copy made on each
        access: the memory keeps them sparse."""
        return None if self._rows is None else self._rows.dense()

    def __len__(self) -> int:
        return 0 if self._rows is None else len(self._rows)

    def __repr__(self) -> str:
        if self._rows is None:
            return "FrameMemory(not fitted)"
        cal = f", threshold {self.threshold():.3f}" if self.median_ is not None else ""
        return f"FrameMemory({len(self)} frames, {len(self.patches)} words{cal})"

    # ------------------------------------------------------------------ building
    @staticmethod
    def _describe(
        patches: PatchMemory, features: PatchFeatures | None, novel_distance: float, nearest=None
    ) -> np.ndarray:
        idx, dist = patches.nearest(features, within=novel_distance) if nearest is None else nearest
        novel = dist.ravel() > novel_distance
        h = np.bincount(idx.ravel()[~novel] + 1, minlength=len(patches) + 1).astype(np.float32)
        h[0] = novel.sum()  # column 0: the novel patches; words are columns 1.. (the memory may grow)
        return h / max(float(h.sum()), 1.0)

    fit_frames, match_frame = Renamed("fit", " (it takes RGB frames)"), Renamed("match", " (of an RGB frame)")

    def fit_features(
        self, features: Sequence[PatchFeatures], labels: Sequence[int] | None = None, progress: bool = False
    ) -> FrameMemory:
        """Remember ``features`` (the training frames, in tour order, as ``patches`` reads them —
        the frames ``patches`` was fitted on); ``labels``: one int per frame (default -1). Returns self."""
        return self._fit(features, labels, progress)

    def _fit(self, features, labels, progress: bool, calibrated=None) -> FrameMemory:
        """:meth:`fit_features`; ``calibrated``: ``(memory of the even frames, the odd frames' nearest
        patches)`` from the patch memory's own calibration on these frames (:meth:`PatchMemory._fit`),
        which this calibration needs too."""
        if self.patches is None or len(self.patches) == 0:
            raise NotFittedError(
                "FrameMemory.fit_features needs a fitted PatchMemory (FrameMemory(patches)); or use fit(frames)"
            )
        features = list(features)
        if not features:
            raise InputError("FrameMemory.fit needs at least one frame")
        if not isinstance(features[0], PatchFeatures):
            raise InputTypeError(
                f"FrameMemory.fit_features takes PatchFeatures (frames go to fit); got {describe_value(features[0])}"
            )
        labels = np.full(len(features), -1, np.int64) if labels is None else np.asarray(labels, np.int64).ravel()
        if labels.shape != (len(features),):
            raise InputError(f"labels must give one label per frame ({len(features)}); got shape {labels.shape}")
        novel = self.patches.threshold(self.patch_multiplier)
        median, spread = self._calibration(features, novel, progress, calibrated) if self.calibrate else (None, None)
        desc = (
            self._describe(self.patches, f, novel)
            for f in show_progress(features, progress, "frame memory", leave=False)
        )
        return self._set(Rows.of(desc, len(self.patches) + 1), labels, novel, median, spread)

    def _calibration(self, features: list[PatchFeatures], novel: float, progress: bool, calibrated=None):
        """The held-out scores' median and spread (see the class)."""
        exclude = self.exclude
        if len(features) < 2 * exclude + 10:
            raise InputError(
                f"calibrating a FrameMemory needs at least {2 * exclude + 10} frames (2 · exclude + 10); got "
                f"{len(features)}"
            )
        evens = features[0::2]
        half, odd = calibrated or (None, None)
        if half is None:
            half = PatchMemory(self.patches.radius, index=self.patches.index)
            half.centroids_ = self.patches.centroids_  # with an index: filed as the whole memory is
            half.fit_features(evens, calibrate=False, progress=progress)
            odd = [None] * len(features[1::2])
        ref = Rows.of(
            self._describe(half, f, novel) for f in show_progress(evens, progress, "frame memory, half", leave=False)
        )
        scores = []
        for k, f in enumerate(show_progress(features[1::2], progress, "frame memory, calibration", leave=False)):
            d = ref.l1(self._describe(half, f, novel, odd[k]))
            far = np.abs(np.arange(0, len(features), 2) - (2 * k + 1)) > exclude
            if far.any():
                scores.append(float(d[far].min()))
        scores = np.array(scores)
        return float(np.median(scores)), float(scores.std())

    def fit(
        self, frames, labels: Sequence[int] | None = None, progress: bool = False, bright: bool = True
    ) -> FrameMemory:
        """:meth:`fit_features` on RGB frames: the patch memory (when not given, ``PatchMemory(radius, config)``)
        is fitted on them with its own features (:meth:`PatchMemory.fit`) first, and its
        calibration's memory of the even frames serves this one's too; with ``bright``, also keeps
        each frame's :func:`bright_cells` (``bright_``, for the lighting test). Returns self."""
        frames = list(frames)
        if frames and isinstance(frames[0], PatchFeatures):
            raise InputTypeError("FrameMemory.fit takes RGB frames; features go to fit_features")
        if self.patches is None:
            self.patches = PatchMemory(self.radius, self.config, self.index)
        calibrated = None
        if len(self.patches) == 0:  # as PatchMemory.fit, keeping its calibration for this one's
            feats = self.patches._frame_features(frames, progress)
            calibrated = self.patches._fit(feats, True, progress)[1:]  # with an index, filed by its centroids
        else:
            feats = [self.patches.features(f) for f in frames]
        self._fit(feats, labels, progress, calibrated)
        if bright:
            self.bright_ = np.array([bright_cells(f, self.patches.config) for f in frames])
        return self

    # ------------------------------------------------------------------ queries
    def describe(
        self, features: PatchFeatures | None, nearest: tuple[np.ndarray, np.ndarray] | None = None
    ) -> np.ndarray:
        """A frame's word histogram (column 0: its novel patches). ``nearest``: the frame's
        ``patches.nearest(features)`` when already computed (its distance grid is the patch
        novelty score too), so the search — most of the cost — runs once per frame."""
        return self._describe(self.patches, features, self.novel_distance_, nearest)

    def match_features(
        self, features: PatchFeatures | None, around: int | None = None, window: int = 10, nearest=None
    ) -> FrameMatch:
        """The remembered frame nearest to a frame's features (as the patch memory reads them);
        with ``around``, among the remembered frames within ``window`` of it only; ``nearest`` as
        in :meth:`describe`."""
        check_is_fitted(self)
        return self._match(self.describe(features, nearest), around, window)

    def _match(self, x: np.ndarray, around: int | None = None, window: int = 10) -> FrameMatch:
        lo, hi = (
            (0, len(self))
            if around is None
            else (max(0, int(around) - window), min(len(self), int(around) + window + 1))
        )
        if lo >= hi:
            raise InputError(f"around={around} lies outside the memory's {len(self)} frames")
        d = self._rows.l1(x, lo, hi)
        i = int(np.argmin(d))
        return FrameMatch(float(d[i]), lo + i, int(self.labels_[lo + i]))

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
            raise InputError("align() got an empty tour")
        if not 1 <= n <= len(self):
            raise InputError(f"frames must lie in [1, {len(self)}]; got {frames}")
        dist = np.array([self._rows.l1(self.describe(f), 0, n) for f in features], np.float64)
        path = dtw_alignment(dist)
        return path, dist[np.arange(len(features)), path]

    def match(self, frame: np.ndarray, around: int | None = None, window: int = 10) -> FrameMatch:
        """:meth:`match_features` of an RGB frame, through the patch memory's own features."""
        check_is_fitted(self)
        return self.match_features(self.patches.features(frame), around, window)

    def local_distances(self, features: PatchFeatures, frame: int, span: int = 20) -> np.ndarray:
        """Each patch's distance to the nearest word used by the remembered frames within
        ``span`` of ``frame`` (e.g. ``match(features).frame``): "seen *here* before", where
        :meth:`PatchMemory.distances` says "seen anywhere". Patches sharing no bin: √2."""
        words = self._local_words(frame, span)
        if words.size == 0:
            return np.full(features.grid_shape, np.sqrt(2.0), np.float32)
        dot = search_nearest(features, _rows_index(self.patches._post, words))[1]
        return chord_distance(dot, np.float32).reshape(features.grid_shape)

    def local_known(
        self, features: PatchFeatures, frame: int, span: int = 20, within: float | None = None
    ) -> np.ndarray:
        """Whether each patch lies within ``within`` (default: the novelty distance,
        ``novel_distance_``) of some word used by the remembered frames within ``span`` of
        ``frame`` — ``local_distances(...) <= within`` (but for a margin of 1e-6 on the dot, as
        :meth:`PatchMemory.nearest`'s ``within``), found faster: the search of a patch stops at the
        first such word (bool grid)."""
        within = self.novel_distance_ if within is None else float(within)
        if not within >= 0:
            raise InputError(f"within must be a distance >= 0 or None; got {within!r}")
        words = self._local_words(frame, span)
        if words.size == 0:
            return np.zeros(features.grid_shape, bool)
        floor = max(0.0, 1.0 - within**2 / 2.0 - 1e-6)
        dot = search_nearest(features, _rows_index(self.patches._post, words), floor, enough=True)[1]
        return (dot >= floor).reshape(features.grid_shape)

    def _local_words(self, frame: int, span: int) -> np.ndarray:
        """The words (patch-memory rows, ascending) of the remembered frames within ``span`` of ``frame``."""
        check_is_fitted(self)
        if not 0 <= frame < len(self):
            raise InputError(f"frame must lie in [0, {len(self)}); got {frame}")
        lo, hi = max(0, frame - span), min(len(self), frame + span + 1)
        cols = self._rows.columns(lo, hi)
        return (cols[cols > 0] - 1).astype(np.int64)

    def threshold(self, multiplier: float = 2.0) -> float:
        """``median + multiplier · std`` of the held-out calibration scores (see the class)."""
        check_is_fitted(self)
        if self.median_ is None or self.spread_ is None:
            raise InputError("this FrameMemory is not calibrated: fit it with FrameMemory(..., calibrate=True)")
        return float(self.median_ + multiplier * self.spread_)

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
            raise InputError(f"labels must give one label per frame ({len(features)}); got shape {lab.shape}")
        if self.bright_ is not None:  # checked before anything changes
            add = (
                np.zeros((len(features), *self.bright_.shape[1:]), bool) if bright is None else np.asarray(bright, bool)
            )
            if add.shape != (len(features), *self.bright_.shape[1:]):
                raise InputError(f"bright must hold one {self.bright_.shape[1:]} grid per frame; got shape {add.shape}")
        nearest = self.patches.remember_frames(features) if patches else [None] * len(features)
        new = Rows.of((self.describe(f, nn) for f, nn in zip(features, nearest)), len(self.patches) + 1)
        self._rows = self._rows.stack(new) if len(features) else self._rows
        self.labels_ = np.concatenate([self.labels_, lab])
        if self.bright_ is not None:
            self.bright_ = np.concatenate([self.bright_, add])
        return len(self)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """One ``.npz`` (no pickle) with the patch memory inside, written to a temporary name and renamed."""
        patch_arrays, patch_meta = self.patches._state()
        meta = {
            "format": _FRAME_FORMAT,
            "format_version": _FRAME_VERSION,
            "novel_distance": self.novel_distance_,
            "median": self.median_,
            "spread": self.spread_,
            "patches": patch_meta,
        }
        d = self._rows
        extra = {} if self.bright_ is None else {"bright": self.bright_}
        return save_npz_atomic(
            Path(path),
            dict(
                **extra,
                **patch_arrays,
                d_rows=d.entry_rows(),
                d_cols=d.indices.astype(np.int64),
                d_vals=d.values,
                d_shape=np.array((len(d), d.width), np.int64),
                labels=self.labels_,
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
            optional=("bright", "centroids", "lists"),  # the patch memory's index, when it has one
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
        try:
            return cls(patches)._set(
                Rows.from_entries(a["d_rows"], a["d_cols"], a["d_vals"], shape),
                a["labels"],
                meta["novel_distance"],
                meta["median"],
                meta["spread"],
                a.get("bright"),
            )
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
            raise InputError(f"length must be >= 1; got {length}")
        self.memory, self.length = memory, int(length)
        self.reset()

    def reset(self) -> None:
        self._recent: list[np.ndarray] = []  # the last frames' distances to every remembered frame
        self.last: FrameMatch | None = None
        self.distances: np.ndarray | None = None

    def step(self, frame: np.ndarray) -> FrameMatch:
        """The next RGB frame, read by the memory's patch memory."""
        return self.step_features(self.memory.patches.features(frame))

    def step_features(
        self, features: PatchFeatures | None, nearest: tuple[np.ndarray, np.ndarray] | None = None
    ) -> FrameMatch:
        """The next frame's features (``nearest`` as in :meth:`FrameMemory.describe`)."""
        n = len(self.memory)
        d = self.memory._rows.l1(self.memory.describe(features, nearest))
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
        self.last = FrameMatch(float(d[j]), j, int(self.memory.labels_[j]))
        return self.last

    def nearest(self) -> FrameMatch:
        """The last frame's own nearest remembered frame — :meth:`FrameMemory.match` of it,
        from the distances the step computed."""
        if self.last is None:
            raise InputError("FrameTracker.nearest() before any step()")
        j = int(np.argmin(self.distances))
        return FrameMatch(float(self.distances[j]), j, int(self.memory.labels_[j]))


def bright_cells(
    frame: np.ndarray, config: FeatureConfig, min_value: float = 0.95, min_fraction: float = 0.5
) -> np.ndarray:
    """The patch cells of an RGB frame at least ``min_fraction`` of whose pixels have HSV value
    ``>= min_value`` — lamps, skylights and windows, where the light is (bool grid)."""
    import cv2

    v = (cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2HSV_FULL)[..., 2] >= min_value * 255).astype(np.uint8)
    return patch_sums(v, config, config.grid_shape(*frame.shape[:2])) >= min_fraction * config.patch_size**2


def _rows_index(index: RowIndex, rows: np.ndarray) -> RowIndex:
    """The :class:`RowIndex` of some rows (ascending) of an indexed matrix, renumbered from 0 — the
    same as ``row_index`` of those rows, its postings filtered from ``index``'s rather than sorted anew."""
    new_id = np.full(index.n_rows, -1, np.int64)
    new_id[rows] = np.arange(rows.size)
    ip, ix, vv = csr_rows(index.indptr, index.indices, index.values, rows)
    colptr, r, v = kept_postings(index.colptr, index.rows, index.vals, new_id)
    _, vr, vvals = kept_postings(index.colptr, index.v_rows, index.v_vals, new_id)
    top = float(row_norms2(ip, vv).max()) if rows.size else 1.0
    return RowIndex(colptr, r, v, vr, vvals, ip, ix, vv, top, int(rows.size))
