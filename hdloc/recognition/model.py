"""The location model: global percepts, regions and their local percept means; recognition of
the region a frame comes from (eq. 4.5), incremental update, and saving. Training is in
``training.py``, streaming in ``streaming.py``, reading a saved model in ``model_io.py``."""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from .._core import threads as _threads
from .._core.progress import progress as _progress
from .._core.renamed import moved_to_constructor
from .._core.units import chord_distance, eq56_terms
from .._core.validation import check_frame, check_frame_size, check_is_fitted, describe
from ..config import LocationConfig, RecognitionConfig
from ..errors import IncompatibleFramesError, InputError, InputTypeError
from ..features.extract import FeatureExtractor, PatchFeatures
from ..percepts.segment import NearestMeanClassifier
from ._kernels import area_distances, mixture_costs
from .info import ModelInfo
from .local_models import averaged_means, local_means
from .model_io import read_model, write_model
from .region_edits import RegionEdits
from .results import Recognition
from .sequences import left_to_right_path, majority_filter
from .state import FORMAT_VERSION, ModelState
from .streaming import StreamingRecognizer
from .training import check_tour_features, learn_state, learn_state_features

__all__ = ["LocationModel", "Recognition", "load_model", "train_location_model", "FORMAT_VERSION"]


class LocationModel(RegionEdits):
    """A trained location model. Make one with :func:`train_location_model` or :func:`load_model`.

    Attributes
    ----------
    percepts_ : (M, n_features) float32 — the global percept means.
    percept_counts_ : (M,) — members of each percept in the training database.
    local_means_ : (J, M, n_features) float32 — each region's local percept means.
    local_counts_ : (J, M) — patches behind each local mean (summed over tours).
    borders_ : (J − 1,) — frames of the first training tour where regions 1.. start.
    curve_, smoothed_curve_ : the perceptual-change curve of the first training tour.
    tours_ : (J,) — training tours that contributed to each region.
    frame_shape_ : (height, width) of the frames it reads.
    frame_region_ : the region of each frame of the first training tour.
    """

    _fitted_attribute = "percepts_"  # None until fit: check_is_fitted reads it
    _not_fitted_hint = "is not trained yet; use hdloc.train_location_model(frames) or hdloc.load_model(path)"

    def __init__(self, config: LocationConfig | None = None, *, seed: int = 0, threads: int | None = None) -> None:
        if config is not None and not isinstance(config, LocationConfig):
            raise InputTypeError(f"config must be a LocationConfig or None; got {describe(config)}")
        if threads is not None:
            _threads.check_count(threads)
        self.config = config or LocationConfig()
        self.seed, self.threads = int(seed), threads  # threads None: hdloc.set_threads' number
        self._extractor = FeatureExtractor(self.config.features)
        self.percepts_: np.ndarray | None = None
        self.places_ = None  # a PlaceRecognizer over the training frames: fit_places

    def fit(
        self,
        frames: Iterable[np.ndarray],
        *renamed,
        progress: bool = False,
        regions: Sequence[int] | None = None,
        segmenter=None,
        **renamed_kw,
    ) -> LocationModel:
        """Learn percepts, regions and local models from the frames of one tour, in order, and
        calibrate the novelty thresholds; :meth:`update` adds further tours. Returns ``self``. The
        arguments are those of :func:`~hdloc.train_location_model`; the seed and the threads are
        the model's own (``LocationModel(config, seed=, threads=)``)."""
        if renamed or renamed_kw:
            raise InputTypeError(moved_to_constructor("LocationModel", renamed, renamed_kw, "config, seed=, threads="))
        threads = _threads.THREADS if self.threads is None else self.threads
        state, feats = learn_state(self.config, frames, self.seed, threads, progress, regions, segmenter)
        return self._fitted(state, feats, threads)

    def fit_features(
        self,
        features: Sequence[PatchFeatures],
        progress: bool = False,
        regions: Sequence[int] | None = None,
        segmenter=None,
    ) -> LocationModel:
        """:meth:`fit` on a tour given as patch features (from :meth:`features`, or a
        :class:`~hdloc.FeatureExtractor` of ``config.features``): the same model as ``fit`` of
        those frames, without reading them again. Returns ``self``."""
        threads = _threads.THREADS if self.threads is None else self.threads
        feats, shape = check_tour_features(features, self.config)
        state = learn_state_features(self.config, feats, shape, self.seed, threads, progress, regions, segmenter)
        return self._fitted(state, feats, threads)

    def _fitted(self, state: ModelState, feats: list[PatchFeatures], threads: int) -> LocationModel:
        self._adopt(state)
        self.places_ = None  # a place memory of an earlier fit would be of other frames
        self.calibrate(feats, threads=threads)
        return self

    # ------------------------------------------------------------------ state

    def _adopt(self, state: ModelState) -> None:
        """Take the fitted arrays of ``state`` (from training or a saved file)."""
        self.percepts_ = np.ascontiguousarray(state.percepts, np.float32)
        self.percept_counts_ = np.asarray(state.percept_counts, np.int64)
        self.local_means_ = np.ascontiguousarray(state.local_means, np.float32)
        self.local_counts_ = np.asarray(state.local_counts, np.int64)
        self.borders_ = np.asarray(state.borders, np.int64)
        self.curve_ = np.asarray(state.curve, np.float64)
        self.smoothed_curve_ = np.asarray(state.smoothed_curve, np.float64)
        self.tours_ = np.asarray(state.tours, np.int64)
        self.frame_shape_ = tuple(int(v) for v in state.frame_shape)
        self.info_ = state.info if isinstance(state.info, ModelInfo) else ModelInfo.from_dict(dict(state.info))
        self.novelty_threshold_ = self.info_.novelty_threshold
        self.region_threshold_ = self.info_.region_threshold
        if state.frame_region is not None:
            self.frame_region_ = np.asarray(state.frame_region, np.int64)
        self._refresh()

    def _refresh(self) -> None:
        j, k, d = self.local_means_.shape
        self._global = NearestMeanClassifier(self.percepts_)
        self._local_t = np.ascontiguousarray(self.local_means_.reshape(j * k, d).T)
        # log frequency of each percept among region j's training patches (add-one smoothed), for
        # RecognitionConfig.score == "likelihood"
        c = self.local_counts_.astype(np.float64) + 1.0
        self._log_freq = np.log(c / c.sum(axis=1, keepdims=True)).ravel()

    @property
    def n_regions(self) -> int:
        check_is_fitted(self)
        return int(self.local_means_.shape[0])

    @property
    def n_percepts(self) -> int:
        check_is_fitted(self)
        return int(self.percepts_.shape[0])

    @property
    def region_starts(self) -> np.ndarray:
        """First frame of every region in the first training tour (0, then the borders)."""
        return np.concatenate([[0], self.borders_])

    def fit_places(
        self, frames: Iterable[np.ndarray], config=None, progress: bool = False, poses: np.ndarray | None = None
    ) -> LocationModel:
        """Remember the first training tour's frames (``frames``, the same tour) in a
        :class:`~hdloc.PlaceRecognizer` labelled by this model's regions: ``places_``. It is saved
        with the model, updated by :meth:`update`, and streamed by :meth:`stream` beside ``A_j``
        (``Recognition.place``); ``poses``: where each frame was taken (``places_.poses_``). Returns
        ``self``."""
        from .places import PlaceRecognizer

        check_is_fitted(self)
        frames = list(frames) if not isinstance(frames, list) else frames
        if frames:  # the place memory answers for this model's frames; it holds the others to frames[0]'s size
            check_frame_size(check_frame(frames[0], "frames[0]").shape, self.frame_shape_, "frames[0]")
        self.places_ = PlaceRecognizer(config).fit(
            frames, list(self.training_regions(len(frames))), progress, poses=poses
        )
        return self

    def with_config(self, config: LocationConfig) -> LocationModel:
        """This fitted model under another recognition setting, e.g. ``normalize_by_present``: a
        copy sharing the fitted arrays (this model is unchanged). The features must be the same."""
        check_is_fitted(self)
        if config.features != self.config.features:
            raise InputError(
                "LocationModel.with_config: the features of a fitted model cannot change (its percepts live in their "
                "space); train a new model"
            )
        new = copy.copy(self)
        new.config = config
        return new

    # ------------------------------------------------------------------ features
    def features(self, frame: np.ndarray) -> PatchFeatures:
        """Patch features of a frame, checked against the training frame size."""
        check_is_fitted(self)
        check_frame(frame, "frame", (self.config.features.patch_size,) * 2)
        check_frame_size(frame.shape, self.frame_shape_)
        return self._extractor.extract(frame)

    # ------------------------------------------------------------------ recognition
    def recognize_features(self, features: PatchFeatures, exclude: np.ndarray | None = None) -> Recognition:
        """Recognition from patch features; ``exclude`` (bool grid) leaves patches out of ``A_j``."""
        return self.recognize_readings(features, (self.config.recognition,), exclude)[0]

    def recognize_readings(
        self, features: PatchFeatures, readings: Sequence[RecognitionConfig], exclude: np.ndarray | None = None
    ) -> list[Recognition]:
        """:meth:`recognize_features` under each of ``readings`` (other settings of how eq. 4.5 scores a
        region: ``normalize_by_present``, ``score``, ``temperature``) from one segmentation of the frame
        by every region's local means: the answers of ``with_config`` models at the cost of one."""
        check_is_fitted(self)
        if features.n_features != self.percepts_.shape[1]:
            raise IncompatibleFramesError(
                f"features have {features.n_features} dimensions; the model's percepts have "
                f"{self.percepts_.shape[1]} (another bin layout)"
            )
        j, k, _ = self.local_means_.shape
        n = features.n_patches
        labels = np.empty((j, n), np.int32)
        best = np.empty((j, n), np.float64)
        present = np.zeros(j, np.int64)
        likelihood = any(r.score == "likelihood" for r in readings)
        dots = np.empty((n, j * k) if likelihood else (0, 0), np.float64)
        include = np.ones(n, np.uint8) if exclude is None else (~np.asarray(exclude, bool).ravel()).astype(np.uint8)
        if include.shape != (n,):
            raise InputError(f"exclude must have one entry per patch ({n}); got {np.shape(exclude)}")
        # eq. 4.5 summed over the percepts present; divided by their number where a reading says so
        total = area_distances(
            features.indptr, features.indices, features.values, self._local_t, j, k, labels, best, present,
            False, include, dots,
        )  # fmt: skip
        per_present = np.where(present > 0, total / np.maximum(present, 1), total)
        out, grid = [], features.grid_shape
        for reading in readings:
            area = per_present if reading.normalize_by_present else total
            if reading.score == "likelihood":
                r = int(np.argmin(mixture_costs(dots, j, k, self._log_freq, include, float(reading.temperature))))
            else:
                r = int(np.argmin(area))
            dist = chord_distance(best[r], np.float32)
            out.append(Recognition(r, area, labels[r].reshape(grid), dist.reshape(grid), int(present[r])))
        return out

    def recognize(self, frame: np.ndarray) -> Recognition:
        """The region an RGB ``uint8`` frame comes from, with every ``A_j`` (eq. 4.5)."""
        return self.recognize_features(self.features(frame))

    def stream(self, reflections=False, frames_per_metre: float = 1 / 0.3048) -> StreamingRecognizer:
        """A streaming recogniser (one frame at a time, with temporal state); with
        ``reflections=True`` it tracks reflections of distant lights
        (``ReflectionDetector.for_model``) and leaves them out of ``A_j``; a configured
        :class:`~hdloc.reflections.ReflectionDetector` may be passed instead of ``True``."""
        check_is_fitted(self)
        return StreamingRecognizer(self, reflections, frames_per_metre)

    # ------------------------------------------------------------------ novelty thresholds
    def calibrate(self, features: Sequence[PatchFeatures], multiplier: float = 1.0, threads: int = 1) -> LocationModel:
        """Novelty thresholds from frames without novel objects (eq. 5.6).

        Patch level: per frame the median of its patch distances ``D_p``; per frame the standard
        deviation of ``D_p`` about the median of those medians; ``T = median(medians) +
        multiplier · median(stds)``. Region level: ``min_j A_j`` over the frames,
        ``median + 2 · std`` (the rule the thesis later used). Stored in ``novelty_threshold_``
        and ``region_threshold_``. ``threads``: frames recognised at once (the kernels release the
        GIL); the thresholds do not depend on it.
        """
        check_is_fitted(self)
        if len(features) < 5:
            raise InputError(f"calibration needs at least 5 frames; got {len(features)}")
        recs = _threads.map_threads(self.recognize_features, features, max(1, threads))
        dists = [r.patch_distances.ravel() for r in recs]
        best = [float(r.distances.min()) for r in recs]
        mm, spread = eq56_terms(dists)
        self.novelty_threshold_ = mm + multiplier * spread
        b = np.array(best)
        self.region_threshold_ = float(np.median(b) + 2.0 * b.std())
        self.info_.novelty_threshold = self.novelty_threshold_
        self.info_.novelty_median = mm
        self.info_.novelty_spread = spread
        self.info_.region_threshold = self.region_threshold_
        return self

    def training_regions(self, n_frames: int) -> np.ndarray:
        """The region of each of the first training tour's ``n_frames`` frames: as discovered
        (``frame_region_``, saved with the model) or, for a model saved without it, by its borders."""
        fr = getattr(self, "frame_region_", None)
        if fr is not None and len(fr) == n_frames:
            return np.asarray(fr)
        out = np.searchsorted(self.borders_, np.arange(n_frames), side="right")
        for start, end, region in self.info_.training_splits:  # see record_training_split
            out[start:end] = region
        return out

    def record_training_split(self, start: int, end: int, region: int) -> None:
        """The first training tour's frames ``[start, end)`` now belong to ``region`` (a piece
        of a split region): :meth:`training_regions` says so from now on, saved models included."""
        check_is_fitted(self)
        if not 0 <= start < end or not 0 <= region < self.n_regions:
            raise InputError(
                f"need 0 <= start < end and a region in [0, {self.n_regions}); got {start}, {end}, {region}"
            )
        self.info_.training_splits.append([int(start), int(end), int(region)])
        fr = getattr(self, "frame_region_", None)
        if fr is not None:
            fr = np.array(fr)
            fr[start:end] = region
            self.frame_region_ = fr

    def add_percept(self, vector: np.ndarray, regions: Sequence[int] | None = None) -> int:
        """Learn a new percept (a confirmed novel object's mean vector): it joins the global
        percepts and the local model of every region (or of ``regions``; the others get the
        vector too, with a count of 0, as an unseen percept keeps its global mean). Returns its label."""
        check_is_fitted(self)
        v = np.asarray(vector, np.float64).ravel()
        if v.shape[0] != self.percepts_.shape[1] or not np.isfinite(v).all() or np.linalg.norm(v) == 0:
            raise InputError(
                f"vector must be a finite non-zero vector of length {self.percepts_.shape[1]}; got shape "
                f"{np.shape(vector)}"
            )
        v = (v / np.linalg.norm(v)).astype(np.float32)
        j = self.n_regions
        self.percepts_ = np.vstack([self.percepts_, v[None]])
        self.percept_counts_ = np.append(self.percept_counts_, 0)
        self.local_means_ = np.concatenate([self.local_means_, np.repeat(v[None, None], j, axis=0)], axis=1)
        counts = np.zeros((j, 1), np.int64)
        if regions is not None:
            counts[list(regions)] = 1
        self.local_counts_ = np.hstack([self.local_counts_, counts])
        self._refresh()
        return int(self.percepts_.shape[0] - 1)

    # ------------------------------------------------------------------ update
    def update(
        self,
        frames: Iterable[np.ndarray],
        labels: Sequence[int] | None = None,
        progress: bool = False,
        assign: str = "sequence",
    ) -> LocationModel:
        """Learn from another tour by averaging local means (Costello (2011), Ch. IV §III.I–J, Table 4-3).

        Frames are assigned to regions by ``labels`` when given, else by this model with
        temporal consistency: ``assign="sequence"`` (default) when the tour drives the same
        route as the first training tour — the regions are visited in the same order, so the
        cheapest left-to-right path through ``A_j`` (Viterbi, one region after another) cuts
        the tour; ``assign="vote"`` for any route — each frame's recognised region, then a
        majority vote over 9 frames. Each region's new local means are averaged with the
        current ones, every tour weighing the same (``RecognitionConfig.update_average``). Returns ``self``.
        """
        if assign not in ("sequence", "vote"):
            raise InputError(f"assign must be 'sequence' or 'vote'; got {assign!r}")
        check_is_fitted(self)
        places = getattr(self, "places_", None)
        feats, descs = [], []
        for f in _progress(frames, progress, "features"):
            feats.append(self.features(f))
            if places is not None:
                descs.append(places.describe(f))
        if not feats:
            raise InputError("update() got an empty tour")
        if places is not None:  # the place memory adds the tour (its own decoding labels it, unless labels are given)
            places.update_features(descs, labels)
        return self._update(feats, labels, assign)

    def update_features(
        self, features: Sequence[PatchFeatures], labels: Sequence[int] | None = None, assign: str = "sequence"
    ) -> LocationModel:
        """:meth:`update` with a tour given as patch features (from :meth:`features`): the same
        model as ``update`` of those frames. A model carrying a place memory (``places_``) needs the
        frames: use :meth:`update`. Returns ``self``."""
        if assign not in ("sequence", "vote"):
            raise InputError(f"assign must be 'sequence' or 'vote'; got {assign!r}")
        check_is_fitted(self)
        if getattr(self, "places_", None) is not None:
            raise InputError("this model carries a place memory, which remembers frames: update it with update(frames)")
        feats = list(features)
        if not feats:
            raise InputError("update_features() got an empty tour")
        for i, f in enumerate(feats):
            if not isinstance(f, PatchFeatures):
                raise InputTypeError(f"features[{i}] must be PatchFeatures (frames go to update); got {describe(f)}")
            check_frame_size(tuple(f.frame_shape), self.frame_shape_, f"features[{i}]")
        return self._update(feats, labels, assign)

    def _update(self, feats: list[PatchFeatures], labels, assign: str) -> LocationModel:
        if labels is not None:
            assign = np.asarray(labels, np.int64)
            if assign.shape != (len(feats),):
                raise InputError(f"labels must have one region per frame ({len(feats)}); got shape {assign.shape}")
            if assign.min() < 0 or assign.max() >= self.n_regions:
                raise InputError(
                    f"labels must lie in [0, {self.n_regions}); got range [{assign.min()}, {assign.max()}]"
                )
        else:
            rec = _threads.map_threads(self.recognize_features, feats, self.threads)
            if assign == "sequence":
                assign = left_to_right_path(np.array([r.distances for r in rec]))
            else:
                assign = majority_filter(np.array([r.region for r in rec]), 9, self.n_regions)
        new_means, new_counts = local_means(feats, assign, self.n_regions, self._global)
        seen = np.bincount(assign, minlength=self.n_regions) > 0
        mode = self.config.recognition.update_average
        self.local_means_ = averaged_means(self.local_means_, self.tours_, new_means, new_counts, seen, mode)
        self.local_counts_ = self.local_counts_ + new_counts
        self.tours_ = self.tours_ + seen
        self.info_.n_tours += 1
        self._refresh()
        return self

    # ------------------------------------------------------------------ persistence
    @classmethod
    def load(cls, path: str | os.PathLike) -> LocationModel:
        """A model written by :meth:`save`; every member and header field is checked, and a bad file
        raises :class:`~hdloc.ModelFormatError` naming the file and the field."""
        config, state, places = read_model(path)
        model = cls(config)
        model._adopt(state)
        model.places_ = places
        return model

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as one ``.npz`` (no pickle) holding its arrays and a JSON header
        (:func:`~hdloc.recognition.model_io.write_model`); an interrupt loses nothing."""
        check_is_fitted(self)
        return write_model(self, path)

    def __repr__(self) -> str:
        if self.percepts_ is None:
            return "LocationModel(untrained)"
        h, w = self.frame_shape_
        return f"LocationModel({self.n_percepts} percepts, {self.n_regions} regions, frames {w}x{h})"


def train_location_model(
    frames: Iterable[np.ndarray],
    config: LocationConfig | None = None,
    seed: int = 0,
    threads: int | None = None,
    progress: bool = False,
    regions: Sequence[int] | None = None,
    segmenter=None,
) -> LocationModel:
    """Learn percepts, regions and local models from the frames of one tour, in order.

    Parameters
    ----------
    frames : iterable of ndarray (H, W, 3) uint8
        One tour, all frames the same size, at least ``max(lags) + 1`` of them.
    config : LocationConfig, optional
    seed : int
        Seeds K-means; the same frames and seed give the same model.
    threads : int, optional
        Worker threads for training (the kernels release the GIL; default: ``hdloc.set_threads``'
        number); results do not depend on it.
    regions : sequence of int, optional
        The region of every frame (0..J-1), given instead of discovered — e.g. the true
        hallways, to separate discovery errors from recognition errors ("oracle regions").
    segmenter : ExactNearestNeighbour or SearchTree, optional
        One of the thesis's earlier methods, trained on labelled vectors, replacing learned percepts:
        its labels segment the training frames into the local models (the global percepts are the
        means of its labelled vectors). Recognition then runs on those local models as usual.
    """
    if config is not None and not isinstance(config, LocationConfig):
        raise InputTypeError(f"config must be a LocationConfig or None; got {describe(config)}")
    return LocationModel(config, seed=seed, threads=threads).fit(
        frames, progress=progress, regions=regions, segmenter=segmenter
    )


def load_model(path: str | os.PathLike) -> LocationModel:
    """Load a model written by :meth:`LocationModel.save` (:meth:`LocationModel.load`); says clearly
    what is wrong with a bad file."""
    return LocationModel.load(path)
