"""A trained region that should be two (Costello (2011), Ch. V §IV.B's first case; the thesis's Ch. IV §IV and V §IV.B).

The thesis's first training tour was taken on a cloudy day, which flattened two peaks of the
perceptual-change curve: "when the other training videos were taken there were prominent
peaks at those locations indicating that areas 5 and 6 should have been split". This finds
exactly that: a further tour of the training route is lined up with the training tour
(:meth:`FrameMemory.align`), its own curve is cut into regions (Costello (2011), Ch. IV §III.H), and a border of the
further tour that lands well inside one trained region — at least ``margin`` frames from the
region's own ends, on the route — says that region should be two. The frames after such a
border may look new (on the bench's world the sunlit stretch the cloudy tour cut into region 1
is 1.6–1.9 from every remembered frame, over the novel-region threshold): the alignment still
holds, since a change of light moves all of a frame's distances alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..features.extract import PatchFeatures
from .change import discover_regions

__all__ = ["SplitCandidate", "find_split_candidates"]


@dataclass
class SplitCandidate:
    """A trained region a further tour cuts in two (or more)."""

    region: int  # the trained region that should be two
    borders: tuple[int, ...]  # the tour's frames where its own curve starts a new region inside it
    training_borders: tuple[int, ...]  # the training-tour frames they line up with
    start: int  # the tour's frames lined up with the region: [start, end)
    end: int
    training_start: int  # the region's training-tour frames: [training_start, training_end)
    training_end: int
    regions: list[int] = field(default_factory=list)  # after the split: the regions covering it, in order
    features: list = field(default_factory=list, repr=False, compare=False)  # the model's features of [start, end)


def _run(labels: np.ndarray, t: int) -> tuple[int, int]:
    """The run of equal labels around ``t``: [lo, hi)."""
    same = labels == labels[t]
    lo, hi = t, t + 1
    while lo > 0 and same[lo - 1]:
        lo -= 1
    while hi < labels.size and same[hi]:
        hi += 1
    return lo, hi


def find_split_candidates(
    model,
    places,
    model_features: Sequence[PatchFeatures],
    memory_features: Sequence[PatchFeatures],
    margin: int | None = None,
) -> list[SplitCandidate]:
    """The trained regions a further tour of the training route says should be split.

    ``places``: a :class:`~hdloc.memory.FrameMemory` whose first ``model.info_.n_frames`` frames are
    the model's training tour, in order; ``model_features`` / ``memory_features``: the tour's
    frames as the model and as ``places.patches`` read them; ``margin`` (default the model's
    ``min_length``): how far inside the region, in training frames, a border must land. Where
    the tour leaves the route (the lined-up path advances at less than half, or more than twice,
    the tour's pace around the border) its borders are a novel place's, not cuts."""
    n_train = int(model.info_.n_frames)
    if not 0 < n_train <= len(places):
        raise InputError(
            f"the place memory holds {len(places)} frames; the model was trained on {n_train}: build it from the "
            "training tour"
        )
    if len(model_features) != len(memory_features):
        raise InputError(
            f"one model and one memory reading per frame; got {len(model_features)} and {len(memory_features)}"
        )
    cfg = model.config.regions
    need = max(cfg.lags) + 2 * cfg.min_length
    if len(model_features) <= need:
        raise InputError(f"finding borders needs a tour of more than {need} frames; got {len(model_features)}")
    margin = cfg.min_length if margin is None else int(margin)
    borders = discover_regions(model_features, cfg).borders
    path, _ = places.align(memory_features, n_train)
    labels = model.training_regions(n_train)
    found: dict[int, SplitCandidate] = {}
    half = max(1, margin // 2)
    for b in borders:
        t = int(path[b])
        lo, hi = _run(labels, t)
        if t - lo < margin or hi - t < margin:
            continue  # a border the model has (the tour's lands a few frames off)
        a, z = max(0, b - half), min(len(path) - 1, b + half)
        if not 0.5 <= (path[z] - path[a]) / max(z - a, 1) <= 2.0:
            continue  # the path stalls (or rushes): the tour is off the route here, a novel place
        r = int(labels[t])
        c = found.get(r)
        if c is None:
            inside = np.flatnonzero((path >= lo) & (path < hi))
            c = found[r] = SplitCandidate(r, (), (), int(inside[0]), int(inside[-1]) + 1, lo, hi)
        c.borders += (int(b),)
        c.training_borders += (t,)
    out = [c for c in found.values() if c.start < c.borders[0] and c.borders[-1] < c.end]
    for c in out:
        c.features = list(model_features[c.start : c.end])
    return sorted(out, key=lambda c: c.start)
