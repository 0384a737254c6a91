"""The global percepts: thinning, sparse K-means, pruning and merging (Costello (2011), Ch. IV §III.C–F),
and nearest-mean segmentation (eq. 4.1/4.2)."""

from .learning import (
    Percepts,
    calibrated_merge_distance,
    kmeans_sparse,
    learn_percepts,
    prune_and_merge,
    stack_features,
    thin_frame,
    thinning_divisor,
)
from .segment import NearestMeanClassifier, image_percept_means, segment_nearest_mean, set_label_threads

__all__ = [
    "Percepts",
    "calibrated_merge_distance",
    "kmeans_sparse",
    "learn_percepts",
    "prune_and_merge",
    "stack_features",
    "thin_frame",
    "thinning_divisor",
    "NearestMeanClassifier",
    "image_percept_means",
    "segment_nearest_mean",
    "set_label_threads",
]
