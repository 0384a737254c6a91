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
from .segment import NearestMeanClassifier, image_percept_means, segment_nearest_mean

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
]


def __getattr__(name: str):
    if name == "set_label_threads":  # an earlier release's setter (for one release)
        raise AttributeError("hdloc.percepts.set_label_threads is hdloc.set_threads: one setting for every kernel")
    raise AttributeError(f"module 'hdloc.percepts' has no attribute {name!r}")
