"""Training a location model on one tour (Costello (2011), Ch. IV §III): features, percepts,
regions, local models; or with given regions, or another segmentation method's percepts."""

from __future__ import annotations

import warnings

import numpy as np

from .._core.progress import progress as _progress
from .._core.validation import check_frame
from ..config import LocationConfig
from ..errors import IncompatibleFramesError, InputError, InputTypeError
from ..features.extract import FeatureExtractor, PatchFeatures
from ..percepts._kernels import label_sums
from ..percepts.learning import learn_percepts
from ..percepts.segment import NearestMeanClassifier
from ..regions.change import Regions, discover_regions
from .info import ModelInfo
from .local_models import local_means
from .state import ModelState

__all__ = ["check_tour_features", "learn_state", "learn_state_features"]


def _segmenter_percepts(segmenter):
    """Unit percept means and a labeler for a segmenter of Costello (2011), Ch. III and VI (labels mapped to 0..M-1)."""
    data = getattr(segmenter, "data", None)
    if data is None or not hasattr(data, "labels"):
        raise InputTypeError(
            "segmenter must be an hdloc earlier-method classifier (ExactNearestNeighbour, SearchTree) built on "
            "LabelledVectors"
        )
    classes = np.unique(data.labels)
    lut = {int(c): i for i, c in enumerate(classes)}
    dense_labels = np.array([lut[int(v)] for v in data.labels], np.int32)
    k = classes.size
    sums, counts = label_sums(data.indptr, data.indices, data.values, dense_labels, k, data.n_features)
    means = (sums / np.linalg.norm(sums, axis=1, keepdims=True)).astype(np.float32)
    table = np.full(int(classes.max()) + 1, 0, np.int32)
    table[classes] = np.arange(k)

    def labeler(f):
        raw = np.asarray(segmenter.segment(f)[0]).ravel()
        return np.ascontiguousarray(table[raw], np.int32)

    return means, counts, labeler


def _tour_features(
    frames, config: LocationConfig, progress: bool, threads: int = 1
) -> tuple[list[PatchFeatures], tuple]:
    """The patch features of one tour's frames, checked: one size, enough frames for eq. 4.4. With
    ``threads`` > 1, frames are extracted in batches over that many threads (OpenCV and the numba
    kernels release the GIL); each frame's features do not depend on it."""
    from concurrent.futures import ThreadPoolExecutor

    extractor = FeatureExtractor(config.features)
    feats: list[PatchFeatures] = []
    shape = None
    batch: list[np.ndarray] = []
    batch_size = 16 * max(1, threads)
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        for i, f in enumerate(_progress(frames, progress, "features")):
            check_frame(f, f"frames[{i}]", (config.features.patch_size,) * 2)
            if shape is None:
                shape = f.shape
            elif f.shape != shape:
                raise IncompatibleFramesError(
                    f"frames[{i}] is {f.shape[1]}x{f.shape[0]} but frames[0] is {shape[1]}x{shape[0]}; a tour's "
                    "frames must share one size"
                )
            batch.append(f)
            if len(batch) == batch_size:
                feats.extend(pool.map(extractor.extract, batch))
                batch = []
        feats.extend(pool.map(extractor.extract, batch))
    _check_length(len(feats), config)
    return feats, shape


def _check_length(n: int, config: LocationConfig) -> None:
    need = max(config.regions.lags) + 1
    if not n:
        raise InputError("cannot train on an empty tour (no frames)")
    if n < need:
        raise InputError(
            f"a tour needs at least {need} frames (the {max(config.regions.lags)}-frame look-back of eq. 4.4); got {n}"
        )


def check_tour_features(feats, config: LocationConfig) -> tuple[list[PatchFeatures], tuple]:
    """A tour given as patch features (from a :class:`~hdloc.FeatureExtractor` of ``config.features``),
    checked as :func:`_tour_features` checks frames; returns them as a list and the frames' (height, width)."""
    feats = list(feats)
    _check_length(len(feats), config)
    n_features = config.features.n_features
    for i, f in enumerate(feats):
        if not isinstance(f, PatchFeatures):
            raise InputTypeError(f"features[{i}] must be PatchFeatures (frames go to fit); got {type(f).__name__}")
        if f.n_features != n_features:
            raise IncompatibleFramesError(
                f"features[{i}] has {f.n_features} bins per patch; the config's features have {n_features}"
            )
        if f.frame_shape != feats[0].frame_shape:
            raise IncompatibleFramesError(
                f"features[{i}] is of a {f.frame_shape[1]}x{f.frame_shape[0]} frame but features[0] of "
                f"{feats[0].frame_shape[1]}x{feats[0].frame_shape[0]}; a tour's frames must share one size"
            )
    return feats, tuple(feats[0].frame_shape)


def _given_regions(regions, n: int) -> Regions:
    given = np.asarray(regions, np.int64)
    if given.shape != (n,):
        raise InputError(f"regions must give one region per frame ({n}); got shape {given.shape}")
    if given.min() < 0 or set(np.unique(given).tolist()) != set(range(int(given.max()) + 1)):
        raise InputError("regions must use every label 0..J-1 at least once")
    starts = np.flatnonzero(np.diff(given) != 0) + 1
    nan = np.full(n, np.nan)
    return Regions(starts, given.astype(np.int32), nan, nan)


def learn_state(
    config: LocationConfig, frames, seed: int, threads: int, progress: bool, regions, segmenter
) -> tuple[ModelState, list[PatchFeatures]]:
    """Percepts, regions and local models from one tour (what :meth:`LocationModel.fit` adopts),
    and the tour's features (for the novelty thresholds' calibration)."""
    feats, shape = _tour_features(frames, config, progress, threads)
    state = learn_state_features(config, feats, shape, seed, threads, progress, regions, segmenter, stacklevel=5)
    return state, feats


def learn_state_features(
    config: LocationConfig, feats, shape, seed: int, threads: int, progress: bool, regions, segmenter, stacklevel=3
) -> ModelState:
    """:func:`learn_state` from the tour's features, checked (:func:`check_tour_features`), and its
    frames' shape; ``stacklevel``: the frame a warning names (3: the caller of ``LocationModel.fit_features``)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xC057]))
    labeler = None
    if segmenter is None:
        percepts = learn_percepts(feats, config.percepts, rng, threads, progress)
    else:
        from ..percepts.learning import Percepts

        means, pcounts, labeler = _segmenter_percepts(segmenter)
        percepts = Percepts(means, pcounts, len(segmenter.data), sum(f.n_patches for f in feats), 0)
    found = discover_regions(feats, config.regions, threads, progress) if regions is None else None
    regions = found if found is not None else _given_regions(regions, len(feats))
    clf = NearestMeanClassifier(percepts.means)
    local, counts = local_means(feats, regions.frame_region, regions.n_regions, clf, labeler)
    info = ModelInfo(
        seed=int(seed),
        segmenter=type(segmenter).__name__ if segmenter is not None else "NearestMean",
        n_frames=len(feats),
        n_vectors=int(percepts.n_vectors),
        n_database=int(percepts.n_database),
        kmeans_iterations=int(percepts.kmeans_iterations),
        merge_distance=float(percepts.merge_distance) if segmenter is None else None,
    )
    state = ModelState(
        percepts.means,
        percepts.counts,
        local,
        counts,
        regions.borders,
        regions.raw,
        regions.smoothed,
        np.ones(regions.n_regions, np.int64),
        shape[:2],
        info,
        regions.frame_region,
    )
    if len(percepts.means) < 3:
        from .places import GreyFootageWarning

        warnings.warn(
            f"the model learned only {len(percepts.means)} percept(s) and {regions.n_regions} region(s), too few to "
            "tell places apart: are the frames grey or nearly uniform? The thesis's method tells places by colour",
            GreyFootageWarning,
            stacklevel=stacklevel,
        )
    return state
