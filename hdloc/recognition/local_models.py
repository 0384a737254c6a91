"""A region's local model: per percept, the normalised mean of the region's patches labelled with it
(Costello (2011), Ch. IV §III.I–J)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..features.extract import PatchFeatures
from ..percepts._kernels import label_sums
from ..percepts.segment import NearestMeanClassifier

__all__ = ["local_means"]


def local_means(
    features: Sequence[PatchFeatures],
    frame_region: np.ndarray,
    n_regions: int,
    global_clf: NearestMeanClassifier,
    labeler=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per region, the normalised mean of the patch vectors labelled i by the global means (Costello (2011),
    Ch. IV §III.I–J),
    or by ``labeler(features) -> labels`` (another segmentation method of Costello (2011), Ch. III and VI).
    A percept never seen in a region keeps the global mean and a count of 0."""
    k, d = global_clf.means.shape
    sums = np.zeros((n_regions, k, d), np.float64)
    counts = np.zeros((n_regions, k), np.int64)
    for f, r in zip(features, frame_region):
        labels = global_clf.dots(f)[0] if labeler is None else labeler(f)
        s, c = label_sums(f.indptr, f.indices, f.values, labels, k, d)
        sums[r] += s
        counts[r] += c
    norms = np.linalg.norm(sums, axis=2, keepdims=True)
    local = np.where(norms > 0, sums / np.where(norms > 0, norms, 1.0), global_clf.means[None].astype(np.float64))
    return local.astype(np.float32), counts


def averaged_means(
    current: np.ndarray, tours: np.ndarray, new_means: np.ndarray, new_counts: np.ndarray, seen: np.ndarray, mode: str
) -> np.ndarray:
    """A further tour's local means averaged into the current ones (Costello (2011), Table 4-3's tours):
    every tour weighing the same (``mode="tours"``), or the new set and the current one half each
    (``"halves"``); a region the tour did not see, or a percept it did not see there, is kept. Unit rows,
    float32."""
    t = tours[:, None, None].astype(np.float64)
    if mode == "halves":
        t = np.minimum(t, 1.0)
    cur = current.astype(np.float64)
    has = (new_counts > 0)[..., None] & seen[:, None, None]
    avg = np.where(has, (cur * t + new_means) / (t + 1), cur)
    avg /= np.linalg.norm(avg, axis=2, keepdims=True)
    return avg.astype(np.float32)
