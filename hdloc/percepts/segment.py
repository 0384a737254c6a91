"""Nearest-mean segmentation (Costello (2011), Ch. IV §III.G, eq. 4.1/4.2) and image percept means (Costello
(2011), Ch. IV §III.I–J)."""

from __future__ import annotations

import numpy as np

from .._core import threads
from .._core.units import chord_distance
from .._core.validation import check_means, describe
from ..errors import InputError, InputTypeError
from ..features.extract import PatchFeatures
from ._kernels import label_sums, nearest_mean

__all__ = ["NearestMeanClassifier", "segment_nearest_mean", "image_percept_means"]


def _check_features(features: object, name: str = "features") -> PatchFeatures:
    if not isinstance(features, PatchFeatures):
        raise InputTypeError(f"{name} must be a PatchFeatures (from hdloc.extract_features); got {describe(features)}")
    return features


_MIN_WORK = 200_000  # non-zeros × means below which a second thread costs more than it saves


class NearestMeanClassifier:
    """Labels patches by their nearest unit-length mean, with the means kept transposed.

    The transpose ``(n_features, K)`` is made once here, so classifying a frame only
    gathers the rows of its non-zeros (FACTS: 0.5–2 ms per 720×480 frame).

    Parameters
    ----------
    means : ndarray of float32, shape (K, n_features)
        Unit-length rows.
    """

    def __init__(self, means: np.ndarray) -> None:
        if not isinstance(means, np.ndarray) or means.ndim != 2:
            raise InputTypeError(f"means must be a 2-D numpy array (K, n_features); got {describe(means)}")
        self.means = check_means(means, means.shape[1])
        self.means.flags.writeable = False
        self.means_t = np.ascontiguousarray(self.means.T)
        self.means_t.flags.writeable = False

    @property
    def n_features(self) -> int:
        return int(self.means.shape[1])

    def dots(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        """Flat ``(labels int32, best dot float64)`` over the Q patches."""
        features = _check_features(features)
        if features.n_features != self.n_features:
            raise InputError(
                f"features have {features.n_features} dimensions but the means have {self.n_features}; "
                "they come from different feature configurations"
            )
        n = features.n_patches
        labels = np.empty(n, np.int32)
        best = np.empty(n, np.float64)
        args = (features.indptr, features.indices, features.values, self.means_t, labels, best)
        t = threads.THREADS if features.nnz * self.means_t.shape[1] >= _MIN_WORK else 1
        parts = threads.split_by_work(features.indptr, t)
        if len(parts) <= 1:
            nearest_mean(*args, 0, n)  # the bounds given: numba's dispatch of omitted arguments is slower
            return labels, best
        others = [threads.pool(t - 1).submit(nearest_mean, *args, a, b) for a, b in parts[1:]]  # disjoint rows
        nearest_mean(*args, *parts[0])
        for f in others:
            f.result()
        return labels, best

    def segment(self, features: PatchFeatures) -> tuple[np.ndarray, np.ndarray]:
        """Label grid (int32) and distance grid ``sqrt(2 - 2 max dot)`` (float32), both ``grid_shape``."""
        labels, best = self.dots(features)
        dist = chord_distance(best, np.float32)
        return labels.reshape(features.grid_shape), dist.reshape(features.grid_shape)


def segment_nearest_mean(
    features: PatchFeatures, means: np.ndarray | NearestMeanClassifier
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-mean segmentation of one frame (eq. 4.1/4.2).

    Parameters
    ----------
    features : PatchFeatures
    means : ndarray of float32, shape (K, n_features), unit rows; or a NearestMeanClassifier
        Pass a :class:`NearestMeanClassifier` when segmenting many frames with the same means:
        it keeps the transposed copy.

    Returns
    -------
    labels : ndarray of int32, shape grid_shape
        ``argmax_i x_i · y_p``; ties go to the lowest index.
    distances : ndarray of float32, shape grid_shape
        ``D_p = sqrt(2 - 2 max_i x_i · y_p)``.
    """
    clf = means if isinstance(means, NearestMeanClassifier) else NearestMeanClassifier(means)
    return clf.segment(features)


def image_percept_means(
    features: PatchFeatures, labels: np.ndarray, n_labels: int, normalize: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Per-label mean of a frame's patch vectors (the image percept means ``y_i`` of Costello (2011), Ch. IV §III.I–J).

    Parameters
    ----------
    features : PatchFeatures
    labels : ndarray of int, shape grid_shape or (Q,)
        Labels in ``[0, n_labels)``.
    n_labels : int
    normalize : bool
        Return unit-length means (the default, as the percept means they are compared with).

    Returns
    -------
    means : ndarray of float32, shape (n_labels, n_features)
        Rows of absent labels are zero.
    counts : ndarray of int64, shape (n_labels,)
    """
    features = _check_features(features)
    labels = np.asarray(labels)
    if labels.size != features.n_patches:
        raise InputError(f"labels must have one entry per patch ({features.n_patches}); got shape {labels.shape}")
    if not np.issubdtype(labels.dtype, np.integer):
        raise InputTypeError(f"labels must be integers; got dtype {labels.dtype}")
    flat = np.ascontiguousarray(labels.ravel(), dtype=np.int32)
    if flat.size and (flat.min() < 0 or flat.max() >= n_labels):
        raise InputError(f"labels must lie in [0, {n_labels}); got range [{flat.min()}, {flat.max()}]")
    sums, counts = label_sums(
        features.indptr, features.indices, features.values, flat, int(n_labels), features.n_features
    )
    if normalize:
        norms = np.linalg.norm(sums, axis=1, keepdims=True)
        sums = np.divide(sums, norms, out=np.zeros_like(sums), where=norms > 0)
    else:
        sums = np.divide(sums, counts[:, None], out=np.zeros_like(sums), where=counts[:, None] > 0)
    return sums.astype(np.float32), counts
